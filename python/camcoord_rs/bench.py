"""Benchmark cases shared by ``benches/`` (pytest-benchmark) and ``camcoord bench``.

Every case is one kernel at one size (m cameras, n objects, p steps) with one callable per
implementation (``rust``, ``numpy``, and where it applies ``filterpy`` or the ``copy``
baseline), all on the same inputs, so ratios are measured side by side in one run.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import local_angles
from .milp import DEFAULT_FOV_MARGIN, build_milp
from .rig import CameraRig, CameraState
from .starts import reach_accels
from .tour import TOUR_STEPS, tour_arrivals
from .tracking import KalmanBank, paper_weights

#: (m, n, p): the paper's size, a mid size, and far beyond the paper.
SIZES = ((2, 20, 30), (4, 100, 30), (8, 500, 60))
DT = 0.02
#: Largest object count at which the reachable-set look search is benchmarked (its NumPy twin,
#: plain Python over polygon vertices, takes ~0.1 s a round at the paper's size) ...
REACH_MAX_OBJECTS = 20
#: ... for a fixed amount of search: the greedy insertion, then rounds until this many in a row
#: found nothing better (no deadline, one thread: both backends make the same decisions).
REACH_STALE_ROUNDS = 5
#: Largest object count at which the tour across cycles is benchmarked (its Python twin's or-opt
#: search grows as n³ slew timings, ~30 ms at the paper's size) ...
TOUR_MAX_OBJECTS = 20


@dataclass
class Inputs:
    rig: CameraRig
    state: CameraState
    means: np.ndarray
    covs: np.ndarray
    positions: np.ndarray
    pos_cov: np.ndarray
    weights: np.ndarray
    mask: np.ndarray
    z: np.ndarray


def make_inputs(m: int, n: int, p: int, seed: int = 0) -> Inputs:
    """A paper-like problem: cameras at height 100 looking down, objects in the air below them."""
    rng = np.random.default_rng(seed)
    positions = np.column_stack([rng.normal(0, 5.5, m), np.full(m, 100.0), rng.normal(0, 5.5, m)])
    rig = CameraRig(positions, np.tile([-np.pi / 2, 0.0], (m, 1)), (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)
    state = CameraState(rng.uniform(-0.5, 0.5, (m, 2)), rng.uniform(-1, 1, (m, 2)), np.zeros((m, 2)))
    means = np.zeros((n, 9))
    means[:, [0, 6]] = rng.normal(0, 20, (n, 2))
    means[:, 3] = rng.uniform(10, 90, n)
    means[:, [1, 4, 7]] = rng.normal(0, 5, (n, 3))
    means[:, 5] = -9.8
    a = rng.normal(0, 0.3, (n, 9, 9))
    covs = np.eye(9) + a @ np.swapaxes(a, 1, 2)
    bank = KalmanBank(means, covs, DT)
    pos, pos_cov = bank.forecast(p)
    return Inputs(
        rig,
        state,
        means,
        covs,
        pos,
        pos_cov,
        paper_weights(pos_cov),
        rng.random(n) < 0.3,
        means[:, [0, 3, 6]] + rng.normal(0, 0.03, (n, 3)),
    )


def _filterpy_forecast(inp: Inputs, p: int):
    from filterpy.kalman import predict

    bank = KalmanBank(inp.means[:1], inp.covs[:1], DT)
    f, q = bank.transition, bank.process_noise
    out = np.empty((inp.means.shape[0], p, 3))
    for j in range(inp.means.shape[0]):
        x, cov = inp.means[j], inp.covs[j]
        out[j, 0] = x[[0, 3, 6]]
        for k in range(1, p):
            x, cov = predict(x, cov, f, q)
            out[j, k] = x[[0, 3, 6]]
    return out


def _filterpy_filters(inp: Inputs):
    from filterpy.kalman import KalmanFilter

    bank = KalmanBank(inp.means[:1], inp.covs[:1], DT)
    filters = []
    for j in range(inp.means.shape[0]):
        kf = KalmanFilter(dim_x=9, dim_z=3)
        kf.F, kf.Q = bank.transition, bank.process_noise
        kf.H = np.zeros((3, 9))
        kf.H[0, 0] = kf.H[1, 3] = kf.H[2, 6] = 1.0
        kf.R = 1e-3 * np.eye(3)
        kf.x, kf.P = inp.means[j].copy(), inp.covs[j].copy()
        filters.append(kf)
    return filters


def _filterpy_step(filters, inp: Inputs):
    for j, kf in enumerate(filters):
        kf.predict()
        if inp.mask[j]:
            kf.update(inp.z[j])


def _bank_step(inp: Inputs, backend: str):
    bank = KalmanBank(inp.means, inp.covs, DT, backend=backend)

    def step():
        bank.predict()
        bank.update(inp.mask, inp.z)

    return step


def _cycle(inp: Inputs, p: int, backend: str):
    """One cycle's whole preprocessing: forecast, weights (41), angles + assembly, passModel."""
    bank = KalmanBank(inp.means, inp.covs, DT, backend=backend)

    def cycle():
        pos, pos_cov = bank.forecast(p)
        w = paper_weights(pos_cov, backend=backend)
        model = build_milp(inp.rig, inp.state, pos, w, DT, backend=backend)
        return model.to_highs()

    return cycle


def _copy_of_outputs(model):
    arrays = [
        model.col_cost,
        model.col_lower,
        model.col_upper,
        model.integrality,
        model.row_lower,
        model.row_upper,
        model.a_start,
        model.a_index,
        model.a_value,
    ]
    return lambda: [np.copy(a) for a in arrays]


def _tour_inputs(inp: Inputs, steps: int = TOUR_STEPS) -> dict:
    """The tour's arguments: the objects' forecast angles over ``steps`` and deadlines spread
    over the tour and past it, every object to visit."""
    n = inp.means.shape[0]
    positions = KalmanBank(inp.means, inp.covs, DT).forecast(steps)[0]
    angles = local_angles(inp.rig, positions, theta0=inp.state.angles[:, 1])
    due = np.random.default_rng(1).permutation(np.linspace(0, 1.2 * steps, n).astype(np.int64))
    return dict(rig=inp.rig, state=inp.state, angles=angles, due=due, todo=np.ones(n, dtype=bool), dt=DT)


def cases(m: int, n: int, p: int, with_filterpy: bool = True) -> dict[str, dict[str, Callable[[], object]]]:
    """kernel group -> implementation -> zero-argument callable, for one size."""
    inp = make_inputs(m, n, p)
    theta0 = inp.state.angles[:, 1]
    model = build_milp(inp.rig, inp.state, inp.positions, inp.weights, DT)
    out = {
        "local_angles": {
            b: (lambda b=b: local_angles(inp.rig, inp.positions, backend=b, theta0=theta0)) for b in ("rust", "numpy")
        },
        "milp_assembly": {
            **{
                b: (lambda b=b: build_milp(inp.rig, inp.state, inp.positions, inp.weights, DT, backend=b))
                for b in ("rust", "numpy")
            },
            "copy": _copy_of_outputs(model),
        },
        "kalman_forecast": {
            b: (lambda b=b: KalmanBank(inp.means, inp.covs, DT, backend=b).forecast(p)) for b in ("rust", "numpy")
        },
        "kalman_step": {b: _bank_step(inp, b) for b in ("rust", "numpy")},
        "cycle_preprocessing": {b: _cycle(inp, p, b) for b in ("rust", "numpy")},
    }
    if n <= REACH_MAX_OBJECTS:
        out["reach_search"] = {
            b: (
                lambda b=b: reach_accels(
                    model,
                    inp.rig,
                    inp.state,
                    inp.weights,
                    DT,
                    DEFAULT_FOV_MARGIN,
                    max_seconds=np.inf,
                    max_stale=REACH_STALE_ROUNDS,
                    restart_after=10**9,
                    threads=1,
                    backend=b,
                )
            )
            for b in ("rust", "numpy")
        }
    if n <= TOUR_MAX_OBJECTS:
        tour_in = _tour_inputs(inp)
        out["tour"] = {b: (lambda b=b: tour_arrivals(**tour_in, backend=b)) for b in ("rust", "numpy")}
    if with_filterpy:
        out["kalman_forecast"]["filterpy"] = lambda: _filterpy_forecast(inp, p)
        filters = _filterpy_filters(inp)
        out["kalman_step"]["filterpy"] = lambda: _filterpy_step(filters, inp)
    return out


def median_seconds(fn: Callable[[], object], min_time: float = 0.3, max_rounds: int = 200) -> float:
    """Median wall time of ``fn`` over rounds until ``min_time`` has passed (at least 5)."""
    fn()  # warm up
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < 5 or (time.perf_counter() - start < min_time and len(times) < max_rounds):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


#: (group, slower implementation, faster implementation): the ratios reported.
RATIOS = (
    ("local_angles", "numpy", "rust"),
    ("milp_assembly", "numpy", "rust"),
    ("kalman_forecast", "numpy", "rust"),
    ("kalman_forecast", "filterpy", "rust"),
    ("kalman_step", "numpy", "rust"),
    ("kalman_step", "filterpy", "rust"),
    ("cycle_preprocessing", "numpy", "rust"),
    ("reach_search", "numpy", "rust"),
    ("tour", "numpy", "rust"),
)


def table(medians: dict[tuple[int, int, int], dict[str, dict[str, float]]]) -> str:
    """Markdown table of medians (ms) and ratios, one row per size and group; the assembly is
    also given against a plain copy of its output, the cycle as a share of a 0.3 s cycle."""
    lines = [
        "| size (m, n, p) | kernel | rust (ms) | numpy (ms) | other (ms) | ratios |",
        "|---|---|---:|---:|---:|---|",
    ]
    for size, groups in medians.items():
        for group, impls in groups.items():
            other = ", ".join(f"{k} {v * 1e3:.3g}" for k, v in impls.items() if k not in ("rust", "numpy"))
            ratios = [
                f"{slow}/{fast} {impls[slow] / impls[fast]:.1f}×"
                for g, slow, fast in RATIOS
                if g == group and slow in impls and fast in impls
            ]
            if group == "milp_assembly" and "copy" in impls:
                ratios.append(f"rust/copy {impls['rust'] / impls['copy']:.2f}")
            if group == "cycle_preprocessing" and "rust" in impls:
                ratios.append(f"{impls['rust'] / 0.3:.1%} of a 0.3 s cycle")
            lines.append(
                f"| {size} | {group} | {impls.get('rust', float('nan')) * 1e3:.3g} | "
                f"{impls.get('numpy', float('nan')) * 1e3:.3g} | {other} | {'; '.join(ratios)} |"
            )
    return "\n".join(lines)


def run(sizes=SIZES, with_filterpy: bool = True, min_time: float = 0.3, progress=print) -> dict:
    """Median seconds per size, group and implementation (every group's implementations timed
    back to back)."""
    out: dict = {}
    for m, n, p in sizes:
        size = (m, n, p)
        out[size] = {}
        for group, impls in cases(m, n, p, with_filterpy=with_filterpy).items():
            out[size][group] = {}
            for name, fn in impls.items():
                # filterpy at the big size takes ~1 s per call: fewer rounds
                out[size][group][name] = median_seconds(fn, min_time if name != "filterpy" else 0.0, 200)
                if progress:
                    progress(f"{size} {group:>20} {name:>8}: {out[size][group][name] * 1e3:9.3f} ms")
    return out


def from_pytest_benchmark(path) -> dict:
    """Kernel medians from a ``pytest benches/ --benchmark-json FILE`` run, keyed like :func:`run`."""
    data = json.loads(Path(path).read_text())
    out: dict = {}
    for b in data["benchmarks"]:
        if "size" not in (b["params"] or {}) or b["extra_info"].get("group") == "plan_batch":
            continue  # the plan_batch benchmarks: see batch_from_pytest_benchmark
        size = tuple(b["params"]["size"])
        group, impl = b["extra_info"]["group"], b["extra_info"]["impl"]
        out.setdefault(size, {}).setdefault(group, {})[impl] = b["stats"]["median"]
    return {s: out[s] for s in SIZES if s in out}


def batch_from_pytest_benchmark(path) -> list[dict]:
    """The plan_batch rows (``benches/test_bench_batch.py``) of a pytest-benchmark JSON: case,
    problems, impl, median wall (s) and median objective (empty if absent)."""
    data = json.loads(Path(path).read_text())
    return [
        {
            **{k: b["extra_info"][k] for k in ("case", "problems", "impl", "median_objective")},
            "wall": b["stats"]["median"],
        }
        for b in data["benchmarks"]
        if b["extra_info"].get("group") == "plan_batch" and "case" in b["extra_info"]
    ]


#: The row each plan_batch case is compared with: the loop of plan, one worker, the Rust batch.
_BATCH_BASE = {"budget": "loop", "work": "batch, 1 worker", "numpy": "batch, rust"}
_BATCH_CASE = {
    "budget": "0.3 s per problem",
    "work": "work limit 80 rounds",
    "numpy": "work limit 5 rounds",
}


def batch_table(rows: list[dict]) -> str:
    """Markdown table of the plan_batch rows: median wall, its ratio to the case's base row (the
    loop within a budget, one worker under a work limit, the Rust batch beside the NumPy one),
    the throughput against it, and the median objective."""
    if not rows:
        return ""
    lines = [
        "| problems at (2, 20, 30) | how | median wall (s) | wall vs base | throughput vs base | median objective |",
        "|---|---|---:|---:|---:|---:|",
    ]
    order = {"budget": 0, "work": 1, "numpy": 2}
    for r in sorted(rows, key=lambda r: (order.get(r["case"], 9), r["problems"], r["impl"] != _BATCH_BASE[r["case"]])):
        base = next(
            (
                x["wall"]
                for x in rows
                if (x["case"], x["problems"], x["impl"]) == (r["case"], r["problems"], _BATCH_BASE[r["case"]])
            ),
            None,
        )
        vs = "" if base is None else f"{r['wall'] / base:.2f}"
        speed = "" if base is None else f"{base / r['wall']:.2f}"
        lines.append(
            f"| {r['problems']}, {_BATCH_CASE[r['case']]} | {r['impl']} | {r['wall']:.3g} | {vs} | {speed} "
            f"| {r['median_objective']:.1f} |"
        )
    return "\n".join(lines)


def quality_from_pytest_benchmark(path) -> list[dict]:
    """The single-cycle plan-quality rows (``benches/test_bench_plan_quality.py``) of a
    pytest-benchmark JSON, by budget and seed (empty if absent)."""
    data = json.loads(Path(path).read_text())
    rows = []
    for b in data["benchmarks"]:
        if "ratio_to_best_known" in b["extra_info"] and b["params"]:
            rows.append({"seed": b["params"]["seed"], "budget": b["params"].get("budget", 0.3), **b["extra_info"]})
    return sorted(rows, key=lambda r: (r["budget"], r["seed"]))


def quality_table(rows: list[dict]) -> str:
    """Markdown table of the plan-quality rows: per seed the paper's model solved by HiGHS (and
    GLPK) in 10 s, ``plan`` at the budget, and both against the best plan known; then medians."""
    if not rows:
        return ""
    lines = [
        "| budget | seed | HiGHS 10 s, paper's model | GLPK 10 s | plan | plan / HiGHS 10 s | best known "
        "| plan / best known | wall (s) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]

    def cell(r, key, spec):
        return format(r[key], spec) if key in r else "–"

    for r in rows:
        lines.append(
            f"| {r['budget']:g} s | {r['seed']} | {cell(r, 'highs_10s', '.1f')} | {cell(r, 'glpk_10s', '.1f')} "
            f"| {r['objective']:.1f} | {cell(r, 'ratio_to_highs_10s', '.3f')} | {r['best_known']:.1f} "
            f"| {r['ratio_to_best_known']:.3f} | {cell(r, 'wall_time', '.3f')} |"
        )
    for budget in sorted({r["budget"] for r in rows}):
        mine = [r for r in rows if r["budget"] == budget]
        highs = [r["ratio_to_highs_10s"] for r in mine if "ratio_to_highs_10s" in r]
        lines.append(
            f"| {budget:g} s | median | | | | {np.median(highs):.3f} | | "
            f"{np.median([r['ratio_to_best_known'] for r in mine]):.3f} | |"
            if highs
            else f"| {budget:g} s | median | | | | – | | {np.median([r['ratio_to_best_known'] for r in mine]):.3f} | |"
        )
    return "\n".join(lines)
