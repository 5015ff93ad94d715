"""Plan quality at the real-time budget: single planning cycles of the paper-like
instance, 2 cameras × 20 objects × 30 steps (``bench.make_inputs``, seeds 0–5).

Each instance is solved twice: the paper's formulation as written (``tighten=False``, no greedy
start) by HiGHS in 10 s, the reference; and plain ``cc.plan(..., time_limit=0.3)``, timed whole.
Both objectives are the paper objective recomputed from the plan's geometry (``Plan.objective``).
The best plan known stands in for the optimum, which HiGHS cannot prove at this size (gaps
above 30 % after 90 s): the best of the reference, 10 s of ``plan`` with neighbourhood search,
and the plans stored in ``data/best_plans_2x20x30.npz`` (found offline by long look searches and
neighbourhood searches), each re-checked and re-valued here.
The ratios land in the benchmark's ``extra_info`` (``camcoord bench --from-json`` does not read
them; docs/performance.md, "Plan quality"). Target: median ratio ≥ 1. GLPK's 10 s result is recorded beside it
when swiglpk is installed. ``test_plan_quality_against_the_budget`` gives the same search 1 s
and 3 s (neighbourhood search on, as it is by default up to 1 s): what more time would buy.
"""

import time
from pathlib import Path

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs import bench

SEEDS = range(12)
STORED = np.load(Path(__file__).parent / "data" / "best_plans_2x20x30.npz")
INPUTS = {s: bench.make_inputs(2, 20, 30, seed=s) for s in SEEDS}
_REFERENCE: dict = {}


def reference(seed: int, solver: str = "highs") -> cc.Plan:
    """The paper's model as written, 10 s of ``solver``."""
    key = (seed, solver)
    if key not in _REFERENCE:
        i = INPUTS[seed]
        _REFERENCE[key] = cc.plan(
            i.rig,
            i.state,
            i.positions,
            i.weights,
            bench.DT,
            time_limit=10.0,
            tighten=False,
            greedy=False,
            reach=False,
            neighbourhood=False,
            solver=solver,
        )
    return _REFERENCE[key]


def stored_value(seed: int) -> float:
    """What the stored best plan of ``seed`` earns, after checking it is kinematically valid."""
    from camcoord_rs.candidates import candidate, plan_valuer

    key = f"seed{seed}"
    if key not in STORED:
        return 0.0
    i = INPUTS[seed]
    model = cc.build_milp(i.rig, i.state, i.positions, i.weights, bench.DT)
    cand = candidate(i.rig, i.state, STORED[key], bench.DT, model, plan_valuer(i.weights), "stored")
    assert cand is not None, f"the stored plan of seed {seed} breaks the kinematics"
    return cand.value


def best_known(seed: int) -> float:
    """The best plan known: the 10 s reference, 10 s of neighbourhood search, or the stored one."""
    i = INPUTS[seed]
    long = cc.plan(i.rig, i.state, i.positions, i.weights, bench.DT, time_limit=10.0, neighbourhood=True)
    return max(long.objective, reference(seed).objective, stored_value(seed))


@pytest.mark.parametrize("seed", SEEDS)
def test_plan_at_real_time_budget(benchmark, seed):
    i = INPUTS[seed]
    ref = reference(seed).objective
    best = best_known(seed)
    benchmark.group = "plan-quality-(2x20x30)-0.3s"
    walls: list[float] = []

    def once():
        t0 = time.perf_counter()
        out = cc.plan(i.rig, i.state, i.positions, i.weights, bench.DT, time_limit=0.3)
        walls.append(time.perf_counter() - t0)
        return out

    result = benchmark.pedantic(once, rounds=1, iterations=1, warmup_rounds=0)
    # a slow machine can leave the paper's model without an incumbent after 10 s (earning 0)
    info = {
        "ratio_to_highs_10s": result.objective / ref if ref > 0 else float("inf"),
        "highs_10s": ref,
        "objective": result.objective,
        "highs_10s_bound": reference(seed).bound,
        "best_known": best,
        "ratio_to_best_known": result.objective / best,
        "wall_time": walls[-1],
        "source": result.source,
        "status": result.status,
    }
    try:
        import swiglpk  # noqa: F401

        info["glpk_10s"] = reference(seed, "glpk").objective
    except ImportError:
        pass
    benchmark.extra_info.update(info)
    assert np.isfinite(result.objective)


@pytest.mark.parametrize("budget", [1.0, 3.0])
@pytest.mark.parametrize("seed", SEEDS)
def test_plan_quality_against_the_budget(benchmark, seed, budget):
    i = INPUTS[seed]
    best = best_known(seed)
    benchmark.group = f"plan-quality-(2x20x30)-{budget:g}s"
    result = benchmark.pedantic(
        lambda: cc.plan(i.rig, i.state, i.positions, i.weights, bench.DT, time_limit=budget, neighbourhood=True),
        rounds=1,
        iterations=1,
        warmup_rounds=0,
    )
    benchmark.extra_info.update(
        {
            "budget": budget,
            "objective": result.objective,
            "best_known": best,
            "ratio_to_best_known": result.objective / best,
            "source": result.source,
        }
    )
    assert np.isfinite(result.objective)
