"""Figures of an experiment folder: the paper's Figures 2–6 and the solver's per-cycle record.

Everything is drawn from the files :func:`camcoord_rs.experiment.write_outputs` wrote
(``metrics.json``, ``cycles.csv``, ``runs/*.npz``), so ``camcoord plot DIR`` redraws a
finished run without simulating again.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .files import replaced_on_success

#: metric name -> (file name, title, y label), the paper's Figures 3–6.
METRIC_FIGURES = {
    "mean_rel_error": (
        "fig3_mean_rel_error.png",
        "Fig. 3 — mean relative position error (49)",
        "mean ‖x̂ − x‖ / (1 + ‖x‖)",
    ),
    "max_error": ("fig4_max_error.png", "Fig. 4 — maximum position error (50)", "max ‖x̂ − x‖"),
    "mean_lambda_max": ("fig5_mean_lambda_max.png", "Fig. 5 — mean largest eigenvalue of P (51)", "mean λ_max(P)"),
    "max_lambda_max": ("fig6_max_lambda_max.png", "Fig. 6 — maximum largest eigenvalue of P (52)", "max λ_max(P)"),
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> None:
    """Save ``fig`` to ``path`` (format by its suffix), whole or not at all."""
    with replaced_on_success(path) as tmp:
        fig.savefig(tmp)


def finish(fig, ax, path: Path) -> Path:
    """Grid, legend, layout; save as PNG and close."""
    plt = _pyplot()
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def _spans_decades(values) -> bool:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x) and x > 0])
    return v.size > 0 and v.max() / v.min() > 100


def _colors(counts):
    plt = _pyplot()
    cmap = plt.get_cmap("viridis")
    return {n: cmap(0.85 * k / max(len(counts) - 1, 1)) for k, n in enumerate(counts)}


def metric_figure(runs: list[dict], metric: str, path: Path) -> Path:
    """One metric against time: a line per object count (thin lines per seed, bold median)."""
    plt = _pyplot()
    fname, title, ylabel = METRIC_FIGURES[metric]
    counts = sorted({r["objects"] for r in runs})
    colors = _colors(counts)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    every: list[float] = []
    for n in counts:
        group = [r for r in runs if r["objects"] == n]
        t = np.asarray(group[0]["time"])
        ys = np.array([r[metric] for r in group], dtype=float)
        every.extend(ys.ravel())
        if len(group) > 1:
            for y in ys:
                ax.plot(t, y, color=colors[n], lw=0.6, alpha=0.35)
            ax.plot(
                t, np.median(ys, axis=0), color=colors[n], lw=1.8, label=f"{n} objects (median of {len(group)} seeds)"
            )
        else:
            ax.plot(t, ys[0], color=colors[n], lw=1.4, label=f"{n} objects")
    if _spans_decades(every):
        ax.set_yscale("log")
    ax.set_xlabel("time (paper units; Δt per step)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return finish(fig, ax, path)


def modes_figure(runs_by_mode: dict[str, list[dict]], path: Path, threshold: float) -> Path:
    """Metric (52), max λ_max(P), against time, one panel per mode and a line per object count
    (the median over seeds): where the paper's formulation loses its objects and the improved mode
    keeps them. ``threshold`` (the tracking level) is drawn as a dashed line."""
    plt = _pyplot()
    modes = list(runs_by_mode)
    counts = sorted({r["objects"] for runs in runs_by_mode.values() for r in runs})
    colors = _colors(counts)
    fig, axes = plt.subplots(1, len(modes), figsize=(6.2 * len(modes), 4.2), dpi=120, sharey=True, squeeze=False)
    for ax, mode in zip(axes[0], modes):
        for n in counts:
            group = [r for r in runs_by_mode[mode] if r["objects"] == n]
            if not group:
                continue
            y = np.median(np.array([r["max_lambda_max"] for r in group], dtype=float), axis=0)
            ax.plot(group[0]["time"], y, color=colors[n], lw=1.4, label=f"{n} objects")
        ax.axhline(threshold, color="grey", ls="--", lw=1, label=f"tracked: ≤ {threshold:g}")
        ax.set_yscale("log")
        ax.set_xlabel("time (paper units)")
        ax.set_title(f"{mode} mode")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel("max λ_max(P), metric (52)")
    fig.suptitle("The largest position uncertainty of any object, two cameras", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def solver_figure(cycles: list[dict], dt: float, path: Path, time_limit: float | None = None) -> Path:
    """Solve time and optimality gap of every planning cycle, a line per object count."""
    plt = _pyplot()
    counts = sorted({int(c["objects"]) for c in cycles})
    colors = _colors(counts)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 6), dpi=120, sharex=True)
    gaps = [100 * float(c["gap"]) for c in cycles if np.isfinite(float(c["gap"]))]
    # gaps against a weak bound (GLPK's root LP) can reach thousands of percent: clip the axis
    cap = 200.0 if gaps and max(gaps) > 200 else max(gaps + [1.0]) * 1.05
    for n in counts:
        for seed in sorted({int(c["seed"]) for c in cycles if int(c["objects"]) == n}):
            rows = [c for c in cycles if int(c["objects"]) == n and int(c["seed"]) == seed]
            t = np.array([int(c["step"]) for c in rows]) * dt
            st = np.array([float(c["solve_time"]) for c in rows])
            gap = np.array([float(c["gap"]) for c in rows])
            label = f"{n} objects" if seed == min(int(c["seed"]) for c in cycles) else None
            ax1.plot(t, st, ".-", color=colors[n], lw=0.8, ms=3, label=label)
            finite = np.isfinite(gap)
            ax2.plot(t[finite], np.minimum(100 * gap[finite], cap), ".-", color=colors[n], lw=0.8, ms=3)
            fallback = np.array([c["source"] != "solver" and c["status"].startswith("fallback") for c in rows])
            if fallback.any():
                ax2.plot(t[fallback], np.full(fallback.sum(), cap), "x", color=colors[n], ms=7, mew=1.5)
    ax2.set_ylim(-0.02 * cap, 1.08 * cap)
    if time_limit:
        ax1.axhline(time_limit, color="grey", ls="--", lw=0.8, label="time limit")
    ax1.set_ylabel("solve time per cycle (s)")
    ax1.set_title("Solver per planning cycle")
    ax1.legend(fontsize=8)
    ax1.grid(True, alpha=0.3)
    ax2.set_ylabel("optimality gap (%, clipped)\n× at the top = no solution")
    ax2.set_xlabel("time (paper units)")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def _direction(elev, azim):
    return np.stack([np.cos(elev) * np.cos(azim), np.sin(elev), np.cos(elev) * np.sin(azim)], axis=-1)


def fov_outline(camera, mount, angles, fov, samples: int = 12, reach: float = 150.0):
    """Points (4·samples, 3) of the field-of-view box's outline where it meets the ground
    (y = 0), or at distance ``reach`` for rays that miss it; and the 4 corner points."""
    elev0, azim0 = mount[0] + angles[0], mount[1] + angles[1]
    h0, h1 = fov[0] / 2, fov[1] / 2
    s = np.linspace(-1, 1, samples)
    one = np.ones_like(s)
    edges = [(-h0 * one, h1 * s), (h0 * s, h1 * one), (h0 * one, -h1 * s), (-h0 * s, -h1 * one)]
    e = np.concatenate([de for de, _ in edges])
    a = np.concatenate([da for _, da in edges])
    d = _direction(elev0 + e, azim0 + a)
    with np.errstate(divide="ignore"):
        t = np.where(d[:, 1] < -1e-9, -camera[1] / d[:, 1], reach)
    pts = camera[None, :] + np.minimum(t, reach)[:, None] * d
    corners = pts[[0, samples, 2 * samples, 3 * samples]]
    return pts, corners


def draw_scene(ax, traj: dict, step: int, title: str = ""):
    """Cameras with their field-of-view pyramids, actual, predicted and observed objects at ``step``
    (0-based index into the trajectory)."""
    ax.cla()
    true = traj["true_pos"][step]
    est = traj["est_pos"][step]
    seen = traj["observed"][step]
    cams = traj["camera_positions"]
    for i, cam in enumerate(cams):
        outline, corners = fov_outline(cam, traj["mount"][i], traj["camera_angles"][step, i], traj["fov"][i])
        loop = np.vstack([outline, outline[:1]])
        ax.plot(loop[:, 0], loop[:, 2], loop[:, 1], color="tab:orange", lw=0.8)
        for c in corners:
            ax.plot([cam[0], c[0]], [cam[2], c[2]], [cam[1], c[1]], color="tab:orange", lw=0.6, alpha=0.7)
        ax.scatter([cam[0]], [cam[2]], [cam[1]], marker="s", s=40, color="black", label="cameras" if i == 0 else None)
    ax.scatter(true[:, 0], true[:, 2], true[:, 1], s=14, color="tab:blue", label="actual")
    ax.scatter(est[:, 0], est[:, 2], est[:, 1], s=18, marker="x", color="tab:red", label="predicted (a priori)")
    if seen.any():
        ax.scatter(
            true[seen, 0],
            true[seen, 2],
            true[seen, 1],
            s=70,
            facecolors="none",
            edgecolors="tab:green",
            linewidths=1.5,
            label="observed",
        )
    for j in range(true.shape[0]):
        ax.plot([true[j, 0], est[j, 0]], [true[j, 2], est[j, 2]], [true[j, 1], est[j, 1]], color="grey", lw=0.5)
    span = max(40.0, float(np.abs(true[:, [0, 2]]).max(initial=0) * 1.1))
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_zlim(0, max(120.0, float(true[:, 1].max(initial=0) * 1.05)))
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_zlabel("y (up)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=7)


def snapshot_figure(traj: dict, step: int, path: Path, label: str = "") -> Path:
    plt = _pyplot()
    fig = plt.figure(figsize=(7, 6.5), dpi=120)
    ax = fig.add_subplot(projection="3d")
    n = traj["true_pos"].shape[1]
    seen = int(traj["observed"][step].sum())
    draw_scene(ax, traj, step, f"Fig. 2 — scene at step {step + 1} ({label}): {seen} of {n} objects in view")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def animation(traj: dict, path: Path, every: int = 5, label: str = "") -> Path:
    """GIF of the scene, one frame every ``every`` steps."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig = plt.figure(figsize=(6, 5.5), dpi=80)
    ax = fig.add_subplot(projection="3d")
    frames = range(0, traj["true_pos"].shape[0], every)

    def frame(k):
        draw_scene(ax, traj, k, f"step {k + 1} ({label})")

    anim = FuncAnimation(fig, frame, frames=frames)
    with replaced_on_success(path) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=10))
    plt.close(fig)
    return path


def load_run(path: Path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def write_figures(
    out_dir, snapshot_step: int | None = None, animate: bool = False, snapshot_run: str | None = None
) -> list[Path]:
    """Every figure of an experiment folder; returns their paths.

    The snapshot (and animation) shows ``snapshot_run`` (a ``runs/*.npz`` stem such as
    ``n20_seed0``; default: the largest object count of the first seed) at ``snapshot_step``
    (1-based; default: the middle of the run).
    """
    out_dir = Path(out_dir)
    doc = json.loads((out_dir / "metrics.json").read_text())
    runs = doc["runs"]
    written = [metric_figure(runs, m, out_dir / METRIC_FIGURES[m][0]) for m in METRIC_FIGURES]
    with open(out_dir / "cycles.csv") as f:
        cycles = list(csv.DictReader(f))
    dt = float(runs[0]["time"][0]) / int(runs[0]["step"][0]) if runs and runs[0]["step"] else 1.0
    time_limit = None
    scen = out_dir / "scenario.toml"
    if scen.exists():
        import tomllib

        time_limit = tomllib.loads(scen.read_text()).get("solver", {}).get("time_limit")
    written.append(solver_figure(cycles, dt, out_dir / "solver.png", time_limit))
    if snapshot_run is None:
        first_seed = runs[0]["seed"]
        biggest = max(r["objects"] for r in runs if r["seed"] == first_seed)
        snapshot_run = f"n{biggest}_seed{first_seed}"
    npz = out_dir / "runs" / f"{snapshot_run}.npz"
    if not npz.exists():
        raise ValueError(f"snapshot_run: no run {snapshot_run!r} in {out_dir / 'runs'}")
    traj = load_run(npz)
    steps = traj["true_pos"].shape[0]
    k = steps // 2 if snapshot_step is None else snapshot_step - 1
    if not 0 <= k < steps:
        raise ValueError(f"snapshot_step: must lie in [1, {steps}], got {snapshot_step}")
    written.append(snapshot_figure(traj, k, out_dir / "fig2_snapshot.png", snapshot_run))
    if animate:
        written.append(animation(traj, out_dir / "fig2_animation.gif", label=snapshot_run))
    return written
