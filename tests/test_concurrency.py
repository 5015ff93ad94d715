"""No needless copies or locks: zero-copy outputs, the GIL released around the kernels, and
plan_batch solving independent problems concurrently."""

import threading
import time

import numpy as np
import pytest
from checks import assert_plan_valid

import camcoord_rs as cc
from camcoord_rs import _core
from scenarios import objects_near, paper_rig, weights_for


def owned_by_rust(arr):
    """The array's memory is a Rust buffer handed over without a copy (rust-numpy's container)."""
    return not arr.flags.owndata and type(arr.base).__name__ == "PySliceContainer"


def test_kernel_outputs_are_handed_over_without_copies():
    rig = paper_rig(2)
    obj = objects_near(rig, 5, 10)
    angles, viewable = _core.local_angles(rig.camera_positions(10), rig.mount, obj)
    assert owned_by_rust(angles) and owned_by_rust(viewable)
    model = cc.build_milp(rig, cc.CameraState.zeros(2), obj, weights_for(5, 10), 0.02)
    for name in (
        "col_cost",
        "col_lower",
        "col_upper",
        "integrality",
        "row_lower",
        "row_upper",
        "a_start",
        "a_index",
        "a_value",
    ):
        assert owned_by_rust(getattr(model, name)), name
    bank = cc.KalmanBank(np.zeros((3, 9)), np.tile(np.eye(9), (3, 1, 1)), 0.02)
    for arr in bank.forecast(5, return_lambda_max=True):
        assert owned_by_rust(arr)
    bank.predict()
    assert owned_by_rust(bank.means) and owned_by_rust(bank.covs)


def probe_ticks_during(call):
    """Timestamps a pure-Python thread records while ``call`` runs in the main thread.

    A Rust call that kept the GIL would run no bytecode, so the interpreter could never
    switch to the probe: no tick would fall inside the call.
    """
    ticks, stop = [], threading.Event()

    def probe():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    t = threading.Thread(target=probe)
    t.start()
    time.sleep(0.02)
    t0 = time.perf_counter()
    call()
    t1 = time.perf_counter()
    stop.set()
    t.join()
    inside = [x for x in ticks if t0 < x < t1]
    return len(inside), t1 - t0


def test_gil_is_released_around_the_kernels():
    m, n, p = 4, 400, 60
    rig = paper_rig(m)
    obj = objects_near(rig, n, p)
    cams = rig.camera_positions(p)
    init = cc.CameraState.zeros(m).stacked()
    w = weights_for(n, p)
    means, covs = np.zeros((n, 9)), np.tile(np.eye(9), (n, 1, 1))
    calls = {
        "local_angles": lambda: [_core.local_angles(cams, rig.mount, obj) for _ in range(3)],
        "build_milp": lambda: _core.build_milp(cams, rig.mount, rig.fov, rig.bounds, init, obj, w, 0.02, 1e-6),
        "kalman_forecast": lambda: [_core.kalman_forecast(means, covs, 0.02, 0.1, p) for _ in range(3)],
    }
    for name, call in calls.items():
        inside, duration = probe_ticks_during(call)
        # a Python loop appends ~1e6-1e7 times a second; with the GIL released it keeps going
        assert inside > 100, f"{name}: only {inside} probe ticks during a {duration * 1e3:.1f} ms call"


def test_plan_batch_equals_one_by_one():
    problems = []
    for s in range(4):
        rig = paper_rig(2, seed=s)
        problems.append(
            cc.Problem(rig, cc.CameraState.zeros(2), objects_near(rig, 3, 20, seed=s), weights_for(3, 20, s), 0.02)
        )
    batch = cc.plan_batch(problems, time_limit=30, workers=2, mip_rel_gap=0.0)
    for prob, got in zip(problems, batch):
        want = cc.plan(prob.rig, prob.state, prob.objects, prob.weights, prob.dt, time_limit=30, mip_rel_gap=0.0)
        assert got.status == want.status == "optimal"
        assert got.solver_objective == pytest.approx(want.solver_objective, rel=1e-9)
    # a solve with HiGHS's default threads still works after the batch's one-thread solves
    after = cc.plan(prob.rig, prob.state, prob.objects, prob.weights, prob.dt, time_limit=5, greedy=False, reach=False)
    assert after.source == "solver" and after.status == "optimal"


def mixed_problems(count, seed=0):
    """Problems of different sizes (1-3 cameras, 2-12 objects, 8-30 steps), moving cameras."""
    rng = np.random.default_rng(seed)
    problems = []
    for b in range(count):
        m, n, p = int(rng.integers(1, 4)), int(rng.integers(2, 13)), int(rng.integers(8, 31))
        rig = paper_rig(m, seed=seed + b)
        state = cc.CameraState(rng.uniform(-0.5, 0.5, (m, 2)), rng.uniform(-2, 2, (m, 2)), np.zeros((m, 2)))
        problems.append(cc.Problem(rig, state, objects_near(rig, n, p, seed=b), weights_for(n, p, b), 0.02))
    return problems


def test_a_work_limited_batch_plans_each_problem_as_plan_does_alone_whatever_the_workers_and_order():
    problems = mixed_problems(7)
    alone = [cc.plan(pr.rig, pr.state, pr.objects, pr.weights, pr.dt, work_limit=12) for pr in problems]
    for workers, order in ((1, range(7)), (2, range(7)), (3, range(6, -1, -1))):
        order = list(order)
        got = cc.plan_batch([problems[b] for b in order], work_limit=12, workers=workers)
        for b, plan in zip(order, got):
            want = alone[b]
            assert plan.source == want.source and plan.status == want.status, (b, workers)
            np.testing.assert_array_equal(plan.accels, want.accels)
            np.testing.assert_array_equal(plan.looks, want.looks)
            assert plan.objective == want.objective
            pr = problems[b]
            assert_plan_valid(plan, pr.rig, pr.state, pr.objects, pr.dt)
    # the NumPy twins make the same looks (their trajectories agree to rounding)
    twins = cc.plan_batch(problems[:2], work_limit=3, backend="numpy", workers=2)
    rust = cc.plan_batch(problems[:2], work_limit=3, workers=2)
    for a, b in zip(twins, rust):
        np.testing.assert_array_equal(a.looks, b.looks)
        np.testing.assert_allclose(a.accels, b.accels, rtol=0, atol=1e-9)


def test_a_timed_batch_keeps_every_plan_valid_within_its_deadline():
    problems = mixed_problems(6, seed=3)
    plans = cc.plan_batch(problems, time_limit=0.2, workers=2)
    assert [p.source for p in plans] != ["fallback"] * 6
    started = time.perf_counter()
    late = cc.plan_batch(problems, time_limit=2.0, workers=2, deadline=0.3)
    wall = time.perf_counter() - started
    # six problems of 2 s on two workers would take 6 s; the deadline stops them all
    assert wall < 2.5, wall
    for plan, pr in zip([*plans, *late], problems * 2):
        assert_plan_valid(plan, pr.rig, pr.state, pr.objects, pr.dt)


def test_plan_batch_rejects_bad_arguments():
    with pytest.raises(ValueError, match="problems"):
        cc.plan_batch([object()])
    rig = paper_rig(1)
    prob = cc.Problem(rig, cc.CameraState.zeros(1), objects_near(rig, 1, 5), weights_for(1, 5), 0.02)
    with pytest.raises(ValueError, match="workers"):
        cc.plan_batch([prob], workers=0)
    with pytest.raises(ValueError, match="deadline"):
        cc.plan_batch([prob], deadline=-1.0)
    with pytest.raises(ValueError, match="time_limit"):
        cc.plan_batch([prob], time_limit=0.0)
    bad = cc.Problem(rig, cc.CameraState.zeros(1), objects_near(rig, 1, 5)[..., :2], weights_for(1, 5), 0.02)
    with pytest.raises(ValueError, match=r"problems\[1\]: objects"):
        cc.plan_batch([prob, bad])


def _plan_status(seed):
    rig = paper_rig(2)
    return cc.plan(
        rig,
        cc.CameraState.zeros(2),
        objects_near(rig, 3, 10, seed=seed),
        weights_for(3, 10),
        0.02,
        time_limit=10,
        greedy=False,
    ).status


def test_solver_threads_are_reused_and_work_in_forked_children():
    import multiprocessing
    import threading

    def solver_threads():
        return sum(t.name == "camcoord-highs" for t in threading.enumerate())

    assert _plan_status(0) == "optimal"
    before = solver_threads()
    for seed in range(1, 5):
        assert _plan_status(seed) == "optimal"
    assert solver_threads() == before  # sequential solves share one thread
    # a forked child inherits the pool but not its threads: it must start its own
    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.map(_plan_status, [5]) == ["optimal"]


def test_default_workers_are_the_cores_the_process_may_run_on(monkeypatch):
    import os

    from camcoord_rs.starts import usable_cores

    # under `taskset -c 0` a machine of many cores gives this process one: the NumPy searches and
    # plan_batch count it as the Rust searches do, not os.cpu_count's machine-wide number
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert usable_cores() == 1
    monkeypatch.delattr(os, "sched_getaffinity")
    assert usable_cores() == 64  # no affinity on the platform: the machine's count
