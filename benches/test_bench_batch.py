"""plan_batch: B = 8 independent problems at (2, 20, 30) under a fixed node limit (the root node,
~8 s of HiGHS work each), solved on one
worker and on two (this machine has 2 cores; target: two workers ≤ 0.6 × one)."""

import pytest

import camcoord_rs as cc
from camcoord_rs import bench

PROBLEMS = [
    cc.Problem(i.rig, i.state, i.positions, i.weights, bench.DT)
    for i in (bench.make_inputs(2, 20, 30, seed=s) for s in range(8))
]


@pytest.mark.parametrize("workers", [1, 2])
def test_plan_batch(benchmark, workers):
    benchmark.group = "plan_batch-8x(2x20x30)"
    benchmark.extra_info.update(group="plan_batch", impl=f"workers={workers}")
    plans = benchmark.pedantic(
        cc.plan_batch,
        args=(PROBLEMS,),
        kwargs=dict(time_limit=30.0, workers=workers, highs={"mip_max_nodes": 1}),
        rounds=2,
        iterations=1,
        warmup_rounds=0,
    )
    assert len(plans) == 8 and all(p.source in ("solver", "warm_start:greedy") for p in plans)
