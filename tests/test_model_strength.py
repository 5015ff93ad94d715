"""The tightened model (reachable ranges) has the paper model's optimum and a tighter bound."""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs.milp import DEFAULT_FOV_MARGIN
from checks import assert_plan_valid
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def lp_relaxation(model):
    h = model.to_highs()
    h.changeColsIntegrality(model.num_col, np.arange(model.num_col, dtype=np.int32),
                            np.zeros(model.num_col, dtype=np.uint8))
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


def pair_rows(model):
    """(rows, 2) column pairs of the rows appended after the layout's (b + b' <= 1)."""
    first = model.layout.num_row
    rows = np.repeat(np.arange(model.num_col), np.diff(model.a_start))
    extra = model.a_index >= first
    cols = rows[extra][np.argsort(model.a_index[extra], kind="stable")]
    assert np.all(model.row_upper[first:] == 1) and np.all(model.a_value[extra] == 1)
    return cols.reshape(-1, 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pair_rows_keep_the_optimum_and_never_loosen_the_relaxation(seed):
    rig, state, obj, w = moving_instance(seed, 6, 12, spread=40.0)
    plans = {g: cc.plan(rig, state, obj, w, DT, time_limit=60, mip_rel_gap=0.0, pair_gap=g, greedy=False)
             for g in (None, 3)}
    assert plans[None].status == plans[3].status == "optimal"
    assert plans[3].solver_objective == pytest.approx(plans[None].solver_objective, rel=1e-7, abs=1e-7)
    plain = cc.build_milp(rig, state, obj, w, DT)
    paired = cc.build_milp(rig, state, obj, w, DT, pair_gap=3)
    assert paired.num_row > plain.num_row
    # the plain model's optimal plan satisfies every pair row: they cut off no plan
    x = plain.solution_from_trajectory(plans[None].angles, plans[None].rates, plans[None].accels, w, rig.fov,
                                       DEFAULT_FOV_MARGIN)
    pairs = pair_rows(paired)
    assert np.all(x[pairs].sum(axis=1) <= 1)
    assert lp_relaxation(paired) <= lp_relaxation(plain) + 1e-9


def test_pair_rows_cut_two_far_apart_looks_at_one_step():
    """Two objects 0.8 rad apart in azimuth, worth much only at step 8: the relaxation of the
    plain model sees both in part (1.54), the pair row b + b' <= 1 leaves the true optimum (1)."""
    rig = paper_rig(1)
    p = 12
    elevation = -np.pi / 2 + 0.5
    dirs = [np.array([np.cos(elevation) * np.cos(t), np.sin(elevation), np.cos(elevation) * np.sin(t)])
            for t in (0.4, -0.4)]
    obj = np.stack([np.tile(rig.positions[0] + 60 * d, (p, 1)) for d in dirs])
    w = np.full((2, p), 1e-3)
    w[:, 8] = 1.0
    state = cc.CameraState.zeros(1)
    plain = lp_relaxation(cc.build_milp(rig, state, obj, w, DT))
    paired = lp_relaxation(cc.build_milp(rig, state, obj, w, DT, pair_gap=0))
    best = cc.plan(rig, state, obj, w, DT, time_limit=30, mip_rel_gap=0.0).solver_objective
    assert best == pytest.approx(1.0, abs=1e-6)
    assert plain > 1.5 and paired < 1.01


def test_pair_rows_hold_for_every_valid_trajectory():
    """No kinematically valid trajectory sees both looks of any pair, also for looks several steps
    apart and for the paper's model as written."""
    rig = paper_rig(1)
    rng = np.random.default_rng(11)
    obj = objects_near(rig, 8, 20, seed=3, spread=8.0)
    w = weights_for(8, 20)
    checked = 0
    for trial in range(200):
        state = cc.CameraState(rng.uniform(-0.3, 0.3, (1, 2)), rng.uniform(-2, 2, (1, 2)), np.zeros((1, 2)))
        model = cc.build_milp(rig, state, obj, w, DT, pair_gap=4, tighten=bool(trial % 2))
        pairs = pair_rows(model)
        assert len(pairs) > 0
        accels = rng.choice([-100.0, 100.0, 0.0], size=(1, 20, 2)) * rng.random((1, 20, 2))
        accels[:, 0] = state.accels
        angles, rates = cc.integrate(state, accels, DT)
        if cc.kinematic_violation(rig, state, angles, rates, accels, DT) > 1e-9:
            continue
        x = model.solution_from_trajectory(angles, rates, accels, w, rig.fov, DEFAULT_FOV_MARGIN)
        assert np.all(x[pairs].sum(axis=1) <= 1)
        checked += int(x[model.layout.b_all].sum() > 1)
    assert checked >= 8  # trajectories that did see several looks were checked
