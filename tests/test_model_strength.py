"""The tightened model (reachable ranges) has the paper model's optimum and a tighter bound."""

import numpy as np
import pytest
from checks import assert_plan_valid

import camcoord_rs as cc
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def lp_relaxation(model):
    h = model.to_highs()
    h.changeColsIntegrality(
        model.num_col, np.arange(model.num_col, dtype=np.int32), np.zeros(model.num_col, dtype=np.uint8)
    )
    h.run()
    return h.getInfo().objective_function_value


def moving_instance(seed, n, p, spread, m=2):
    """rig, a state with the cameras turning, objects and weights: a small random cycle."""
    rig = paper_rig(m, seed=seed)
    obj = objects_near(rig, n, p, seed=seed, spread=spread)
    w = weights_for(n, p, seed=seed)
    rng = np.random.default_rng(seed)
    state = cc.CameraState(rng.uniform(-0.5, 0.5, (m, 2)), rng.uniform(-3, 3, (m, 2)), np.zeros((m, 2)))
    return rig, state, obj, w


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_same_optimum_tighter_relaxation(seed):
    rig, state, obj, w = moving_instance(seed, 5, 30, spread=30.0)
    plans = {t: cc.plan(rig, state, obj, w, DT, time_limit=60, mip_rel_gap=0.0, tighten=t) for t in (True, False)}
    assert plans[True].status == plans[False].status == "optimal"
    assert plans[True].solver_objective == pytest.approx(plans[False].solver_objective, rel=1e-7, abs=1e-7)
    strong = lp_relaxation(cc.build_milp(rig, state, obj, w, DT, tighten=True))
    weak = lp_relaxation(cc.build_milp(rig, state, obj, w, DT, tighten=False))
    assert plans[True].solver_objective <= strong + 1e-6
    assert strong < weak - 1e-6  # strictly tighter bound
    assert_plan_valid(plans[True], rig, state, obj, DT)


def test_every_valid_trajectory_stays_in_the_reachable_ranges():
    rig = paper_rig(2)
    rng = np.random.default_rng(5)
    for _ in range(50):
        state = cc.CameraState(rng.uniform(-3, 3, (2, 2)), rng.uniform(-5, 5, (2, 2)), rng.uniform(-50, 50, (2, 2)))
        reach = cc.reachable_angles(rig, state, 30, DT)
        accels = rng.choice([-100.0, 100.0, 0.0], size=(2, 30, 2)) * rng.random((2, 30, 2))
        accels[:, 0] = state.accels
        angles, rates = cc.integrate(state, accels, DT)
        valid = cc.kinematic_violation(rig, state, angles, rates, accels, DT) <= 1e-9
        if not valid:
            continue
        a = np.transpose(angles, (0, 2, 1))  # (m, 2, p)
        assert np.all(a >= reach[..., 0] - 1e-12) and np.all(a <= reach[..., 1] + 1e-12)


def test_unreachable_looks_are_fixed_to_zero():
    rig = paper_rig(1)
    obj = objects_near(rig, 1, 10)
    # an object far to the side: elevation offset ~1.3 rad, beyond reach in the first steps
    obj[0, :, :] = rig.positions[0] + np.array([100.0, -30.0, 0.0])
    model = cc.build_milp(rig, cc.CameraState.zeros(1), obj, np.ones((1, 10)), DT)
    b = model.col_upper[model.layout.b(0, 0, np.arange(10))]
    assert b[0] == 0 and b[1] == 0  # cannot be reached at steps 0 and 1
    loose = cc.build_milp(rig, cc.CameraState.zeros(1), obj, np.ones((1, 10)), DT, tighten=False)
    assert np.all(loose.col_upper[loose.layout.b(0, 0, np.arange(10))] == 1)
