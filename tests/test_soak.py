"""Long runs, behind the ``slow`` marker (``python -m pytest -m slow``, about 16 minutes on two
cores; docs/robustness.md): a real-time closed loop of 20 000 steps with respawning objects in
each mode, and the property tests and Rust fuzz targets with many times their usual cases."""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs.scenario import Scenario
from camcoord_rs.sim import PaperWorld, step_metrics

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow

#: Steps of each soak, and the step after which its memory is taken as the start (imports,
#: the first models and the solver threads all in place).
SOAK_STEPS, WARM_STEPS = 20_000, 1_000
#: How much the peak memory may grow from the warm-up to the end.
MEMORY_GROWTH = 0.05


def memory_mb() -> dict:
    """This process's resident memory now and its peak so far (MB), from /proc."""
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(value.split()[0]) / 1024
    return out


@pytest.mark.parametrize("mode", ["paper", "improved"])
def test_a_real_time_soak_keeps_its_memory_its_numbers_and_its_budget(mode):
    objects = 20
    sc = Scenario(run={"steps": SOAK_STEPS}, planner={"mode": mode, "realtime": True})
    world = PaperWorld(sc, objects, seed=0)
    p0 = np.tile(np.eye(9), (objects, 1, 1))
    bank = cc.KalmanBank(world.states, p0, sc.run.dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, sc.run.dt, sc.run.horizon, mode=mode, realtime=True)
    budget = ctrl.options.time_limit
    walls, statuses, not_finite, respawns = [], set(), 0, 0
    start = None
    t0 = time.perf_counter()
    for t in range(1, SOAK_STEPS + 1):
        command = ctrl.next_command()
        # the records are read and dropped: memory that grows is then the controller's own
        walls += [c.wall_time for c in ctrl.cycles]
        statuses |= {c.status for c in ctrl.cycles}
        ctrl.cycles.clear()
        respawned = world.step()
        ctrl.predict()
        if respawned.any():
            idx = np.flatnonzero(respawned)
            respawns += idx.size
            bank.reset(idx, world.states[idx], p0[idx])
        metrics = step_metrics(world.positions, bank.positions, bank.position_covs)
        not_finite += sum(not math.isfinite(v) for v in metrics.values())
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
        if t == WARM_STEPS:
            start = memory_mb()
    end = memory_mb()
    walls_ = np.array(walls)
    report = (
        f"{mode}: {SOAK_STEPS} steps in {time.perf_counter() - t0:.0f} s, {walls_.size} cycles, wall time median "
        f"{np.median(walls_):.3f} s, max {walls_.max():.3f} s (budget {budget:.3f} s), {respawns} respawns, "
        f"memory at step {WARM_STEPS} {start}, at the end {end} MB"
    )
    print(report)
    assert start is not None and respawns > 0
    assert not_finite == 0, report
    assert not any(s.startswith("fallback:error") for s in statuses), statuses
    assert walls_.size == -(-SOAK_STEPS // ctrl.execute)
    assert walls_.max() <= budget, report
    assert end["VmHWM"] <= (1 + MEMORY_GROWTH) * start["VmHWM"], report


def test_the_property_tests_hold_over_many_more_examples():
    """The hypothesis property tests with 20 times their examples."""
    tests = ["test_plans.py", "test_recursive.py", "test_hostile.py", "test_tour.py"]
    env = dict(os.environ, CAMCOORD_FUZZ_SCALE="20")
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *(f"tests/{t}" for t in tests)],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]


def test_the_rust_fuzz_targets_hold_over_20000_cases():
    env = dict(os.environ, PROPTEST_CASES="20000")
    done = subprocess.run(
        ["cargo", "test", "--release", "--quiet", "fuzz"], env=env, cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
