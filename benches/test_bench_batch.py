"""plan_batch against a loop of plan, problems at (2, 20, 30) (docs/performance.md, "Many problems
at once"; `camcoord bench --from-json FILE` makes the table):

- budget: B = 8 problems, 0.3 s each: the loop, and plan_batch on 2 workers (target: at most 0.55
  of the loop's wall, a median objective at least the loop's);
- work: B = 8 and 64 with a work limit of 80 rounds: the loop, plan_batch on 1 and on 2 workers
  (target: 2 workers at least 1.9 times the throughput of 1; every plan the loop's, checked);
- numpy: plan_batch on the NumPy twins at B = 8 and 64 against the Rust batch, both on 2 workers,
  with a work limit of 5 rounds (the twin's look search is some 500 times slower).
"""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs import bench

PROBLEMS = [
    cc.Problem(i.rig, i.state, i.positions, i.weights, bench.DT)
    for i in (bench.make_inputs(2, 20, 30, seed=s) for s in range(64))
]
WORK = {"work": 80, "numpy": 5}
_loops: dict = {}


def loop_of_plan(problems, **settings):
    return [cc.plan(p.rig, p.state, p.objects, p.weights, p.dt, **settings) for p in problems]


def loop_plans(size, case):
    """The loop's plans of a work-limited case, computed once (they are the same every time)."""
    if (size, case) not in _loops:
        _loops[size, case] = loop_of_plan(PROBLEMS[:size], work_limit=WORK[case], backend="rust")
    return _loops[size, case]


def record(benchmark, case, size, impl, plans):
    objectives = [p.objective for p in plans]
    benchmark.extra_info.update(
        group="plan_batch", case=case, problems=size, impl=impl, median_objective=float(np.median(objectives))
    )


@pytest.mark.parametrize("impl", ["loop", "batch, 2 workers"])
def test_batch_within_a_budget(benchmark, impl):
    benchmark.group = "plan_batch budget 8x(2x20x30) 0.3 s"
    problems = PROBLEMS[:8]
    if impl == "loop":
        run, kwargs = loop_of_plan, dict(time_limit=0.3)
    else:
        run, kwargs = cc.plan_batch, dict(time_limit=0.3, workers=2)
    plans = benchmark.pedantic(run, args=(problems,), kwargs=kwargs, rounds=5, iterations=1, warmup_rounds=1)
    assert len(plans) == 8
    record(benchmark, "budget", 8, impl, plans)


@pytest.mark.parametrize("size", [8, 64])
@pytest.mark.parametrize("impl", ["loop", "batch, 1 worker", "batch, 2 workers"])
def test_batch_under_a_work_limit(benchmark, size, impl):
    benchmark.group = f"plan_batch work {size}x(2x20x30) 80 rounds"
    problems = PROBLEMS[:size]
    if impl == "loop":
        run, kwargs = loop_of_plan, dict(work_limit=WORK["work"])
    else:
        run, kwargs = cc.plan_batch, dict(work_limit=WORK["work"], workers=1 if "1 worker" in impl else 2)
    plans = benchmark.pedantic(run, args=(problems,), kwargs=kwargs, rounds=7, iterations=1, warmup_rounds=1)
    for got, want in zip(plans, loop_plans(size, "work")):
        np.testing.assert_array_equal(got.accels, want.accels)
    record(benchmark, "work", size, impl, plans)


@pytest.mark.parametrize("size", [8, 64])
@pytest.mark.parametrize("backend", ["rust", "numpy"])
def test_batch_on_the_numpy_twins(benchmark, size, backend):
    benchmark.group = f"plan_batch numpy {size}x(2x20x30) 5 rounds"
    plans = benchmark.pedantic(
        cc.plan_batch,
        args=(PROBLEMS[:size],),
        kwargs=dict(work_limit=WORK["numpy"], workers=2, backend=backend),
        rounds=1 if backend == "numpy" else 3,
        iterations=1,
        warmup_rounds=0,
    )
    for got, want in zip(plans, loop_plans(size, "numpy")):
        np.testing.assert_array_equal(got.looks, want.looks)
    record(benchmark, "numpy", size, f"batch, {backend}", plans)
