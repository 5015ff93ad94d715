"""How many objects a rig keeps tracked: the paper scenario for many object counts, several
seeds, paper vs improved mode, each cycle bounded by its real-time budget (``camcoord capacity``).
Optionally also ``"clairvoyant"``: the improved mode planning on the true future positions
(``planner.clairvoyant``), what better estimates alone could give on the rig.

Tracking metric: the 95th percentile over steps ``first``..``steps`` of metric (52), max λ_max(P);
an object count is tracked for a seed when it is ≤ 10 (:data:`TRACKED`).
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from .sim.metrics import TRACKED
from .policy import MODES
from .scenario import Scenario

#: Rows of the study and the scenario settings each stands for: the planner modes (planning on
#: the filters, even when the scenario says ``planner.clairvoyant``: a row is what its label
#: says), and the clairvoyant improved mode (a diagnostic).
_ROW_SETTINGS = {**{mode: {"mode": mode, "clairvoyant": False} for mode in MODES},
                 "clairvoyant": {"mode": "improved", "clairvoyant": True}}
CAPACITY_MODES = tuple(_ROW_SETTINGS)


def _one(args) -> dict:
    from .experiment import simulate

    scenario, mode, n, seed, first = args
    sc = replace(scenario, realtime=True, **_ROW_SETTINGS[mode])
    run = simulate(sc, n, seed)
    lam = np.asarray(run.series["max_lambda_max"][first - 1:])
    walls = [c.wall_time for c in run.cycles]
    return {"mode": mode, "objects": n, "seed": seed, "metric": float(np.percentile(lam, 95)),
            # steadier than the 95th percentile, which one lost object decides
            "tracked_steps": float(np.mean(lam <= TRACKED)),
            "tracked_objects": float(np.mean(run.series["tracked_share"][first - 1:])),
            "median_cycle_wall_time": float(np.median(walls)), "max_cycle_wall_time": float(np.max(walls)),
            "fallback_cycles": sum(c.source == "fallback" for c in run.cycles), "cycles": len(run.cycles)}


def run_capacity(scenario: Scenario, counts, seeds, modes=("paper", "improved"), first: int = 200, jobs: int = 1,
                 progress=None) -> list[dict]:
    """One realtime closed-loop simulation per (mode, count, seed); returns a row for each."""
    bad = [m for m in modes if m not in CAPACITY_MODES]
    if bad:
        raise ValueError(f"modes: must be among {CAPACITY_MODES}, got {bad}")
    if first > scenario.steps:
        raise ValueError(f"first: the metric window starts at step {first}, after the last step {scenario.steps}")
    tasks = [(scenario, mode, int(n), int(seed), first) for mode in modes for n in counts for seed in seeds]
    rows = []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for row in pool.map(_one, tasks):
                rows.append(row)
                if progress:
                    progress(row)
    else:
        for t in tasks:
            rows.append(_one(t))
            if progress:
                progress(rows[-1])
    return rows


def summary(rows: list[dict]) -> dict:
    """mode -> count -> {median, min, max, tracked (seeds), seeds, tracked_steps (median share of
    the window's steps at which every object is tracked), tracked_objects (median share of the
    window's object-steps that are tracked)}."""
    out: dict = {}
    for r in rows:
        out.setdefault(r["mode"], {}).setdefault(r["objects"], []).append(r)
    summ: dict = {}
    for mode, by_n in out.items():
        summ[mode] = {}
        for n, rs in sorted(by_n.items()):
            v = [r["metric"] for r in rs]
            summ[mode][n] = {"median": float(np.median(v)), "min": float(min(v)), "max": float(max(v)),
                             "tracked": int(sum(x <= TRACKED for x in v)), "seeds": len(v),
                             "tracked_steps": float(np.median([r.get("tracked_steps", np.nan) for r in rs])),
                             "tracked_objects": float(np.median([r.get("tracked_objects", np.nan) for r in rs]))}
    return summ


def capacity_figure(rows: list[dict], path: Path) -> Path:
    from .plots import _pyplot, finish

    plt = _pyplot()
    summ = summary(rows)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    for mode, color in zip(summ, ("tab:red", "tab:blue", "tab:green")):
        ns = sorted(summ[mode])
        med = [summ[mode][n]["median"] for n in ns]
        lo = [summ[mode][n]["min"] for n in ns]
        hi = [summ[mode][n]["max"] for n in ns]
        ax.fill_between(ns, lo, hi, color=color, alpha=0.15)
        label = "clairvoyant improved mode" if mode == "clairvoyant" else f"{mode} mode"
        ax.plot(ns, med, "o-", color=color, label=f"{label} (median, band = min–max over seeds)")
        xs = [r["objects"] for r in rows if r["mode"] == mode]
        ys = [r["metric"] for r in rows if r["mode"] == mode]
        ax.plot(xs, ys, ".", color=color, alpha=0.5, ms=4)
    ax.axhline(TRACKED, color="grey", ls="--", lw=1, label=f"tracked: ≤ {TRACKED:g}")
    ax.set_yscale("log")
    ax.set_xlabel("objects")
    ax.set_ylabel("95th percentile of max λ_max(P)")
    ax.set_title("Tracking capacity of two cameras, real-time planning (0.3 s per cycle)")
    return finish(fig, ax, path)


def capacity_table(rows: list[dict]) -> str:
    summ = summary(rows)
    modes = list(summ)
    counts = sorted({n for m in modes for n in summ[m]})
    head = ("| objects | " + " | ".join(f"{m}: median (min–max), tracked seeds, steps all tracked, object-steps tracked"
                                       for m in modes) + " |")
    lines = [head, "|---:|" + "---|" * len(modes)]
    for n in counts:
        cells = []
        for m in modes:
            c = summ[m].get(n)
            cells.append("–" if c is None else f"{c['median']:.3g} ({c['min']:.3g}–{c['max']:.3g}), {c['tracked']}/{c['seeds']}, "
                                               f"{100 * c['tracked_steps']:.0f} %, {100 * c['tracked_objects']:.0f} %")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_capacity(rows: list[dict], out_dir: Path) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"rows": rows, "summary": {m: {str(n): v for n, v in s.items()} for m, s in summary(rows).items()},
           "tracked_threshold": TRACKED}
    (out_dir / "capacity.json").write_text(json.dumps(doc, indent=1))
    capacity_figure(rows, out_dir / "capacity.png")
    (out_dir / "capacity.md").write_text(capacity_table(rows) + "\n")
    return doc
