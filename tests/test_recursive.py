"""Recursive feasibility: every plan ends in the braking set, so the state any plan leaves the
cameras in admits a valid plan again, whatever the objects do (kinematics.py)."""

import numpy as np
import pytest
from checks import assert_plan_valid, paper_value
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import camcoord_rs as cc
from camcoord_rs.experiment import simulate
from camcoord_rs.horizon import shifted_accels
from camcoord_rs.kinematics import braking_accels, braking_margin, braking_set_rows, in_braking_set, stopping_distance
from camcoord_rs.scenario import Scenario
from scenarios import examples

DT = 0.02


def brute_stop(v, decel, dt=DT):
    """Distance an axis moving at v >= 0 covers braking at decel, one step at a time."""
    x = 0.0
    while v > 0:
        a = max(-decel, -v / dt)
        x += dt * v + 0.5 * dt * dt * a
        v += dt * a
    return x


@pytest.mark.parametrize("decel", [100.0, 6.0, 0.7])
def test_the_stopping_distance_is_what_braking_step_by_step_travels(decel):
    for v in np.concatenate([[0.0, 1e-9], np.linspace(0.01, 10.0, 37), [decel * DT, 3 * decel * DT]]):
        assert stopping_distance(v, decel, DT) == pytest.approx(brute_stop(v, decel), abs=1e-12, rel=1e-12)
    assert stopping_distance(1.0, 0.0, DT) == np.inf and stopping_distance(0.0, 0.0, DT) == 0.0


def tight_rig(m=2, angle=(-0.3, 0.2), rate=10.0, accel=(-6.0, 4.0)):
    lim = np.array([[angle, (-0.5, 0.6)]] * m)
    acc = np.array([[accel, (-5.0, 8.0)]] * m)
    return cc.CameraRig(
        [[5.0 * i, 100.0, 0.0] for i in range(m)], [[-np.pi / 2, 0.0]] * m, (0.26, 0.26), lim, rate, acc
    )


def test_the_rows_hold_exactly_the_states_that_can_brake_in_time():
    rig = tight_rig(1)
    rows = braking_set_rows(rig, DT)
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.3, 0.2, 4000)
    v = rng.uniform(-10.0, 10.0, 4000)
    angles = np.stack([x, np.zeros_like(x)], -1)[None]
    rates = np.stack([v, np.zeros_like(v)], -1)[None]
    margin = braking_margin(rows, 1, angles, rates)[0]
    # the exact condition, from the stopping distance both ways (acceleration limits -6 and 4)
    up = 0.2 - (x + stopping_distance(v, 6.0, DT))
    down = (x - stopping_distance(-v, 4.0, DT)) + 0.3
    exact = np.minimum(up, down)
    inside = margin >= 0
    assert inside.sum() > 500 and (~inside).sum() > 500  # both sides are sampled
    # the rows are at least as strict as the exact set (chords above the distance), never looser
    assert np.all(exact[inside] >= -1e-12)
    # ... and no stricter than the chords allow: states well inside the exact set are inside the rows
    assert np.all(inside[exact > 0.02])
    # braking from every state the rows let in stays within the bounds
    for k in rng.choice(np.flatnonzero(inside), 50, replace=False):
        acc = braking_accels(rig, angles[:, k], rates[:, k], 200, DT)
        state = cc.CameraState(angles[:, k], rates[:, k], acc[:, 0])
        a, r = cc.integrate(state, acc, DT)
        assert cc.kinematic_violation(rig, state, a, r, acc, DT) <= 1e-9


def test_the_model_keeps_its_last_step_in_the_braking_set_and_stays_valid_csc():
    rig = tight_rig(2)
    rng = np.random.default_rng(0)
    obj = rng.normal([0.0, 40.0, 0.0], [20.0, 3.0, 20.0], (4, 12, 3))
    w = rng.uniform(1.0, 2.0, (4, 12))
    state = cc.CameraState(np.array([[0.05, 0.0], [-0.2, 0.3]]), np.array([[1.0, -2.0], [0.5, 1.0]]), np.zeros((2, 2)))
    model = cc.build_milp(rig, state, obj, w, DT)
    # step 1 (after the current, fixed acceleration) lies in the braking set: a valid plan exists
    assert in_braking_set(model.braking_set, 2, (state.angles + DT * state.rates)[:, None], state.rates[:, None]).all()
    plain = cc.build_milp(rig, state, obj, w, DT, tighten=False)
    assert model.braking_rows == len(model.braking_set) > 0 and plain.braking_rows == 0
    assert model.num_row == model.layout.num_row + model.braking_rows
    for c in range(model.num_col):  # every column's rows still strictly increase
        idx = model.a_index[model.a_start[c] : model.a_start[c + 1]]
        assert np.all(np.diff(idx) > 0) and np.all(idx < model.num_row)
    res = cc.solve_model(model, 30.0, 0.0)
    assert res.status == "optimal"
    lay = model.layout
    x = res.col_value
    i, a, k = np.ix_(np.arange(2), np.arange(2), [lay.p - 1])
    angles = np.transpose(x[lay.cont(i, a, 0, k)], (0, 2, 1))
    rates = np.transpose(x[lay.cont(i, a, 1, k)], (0, 2, 1))
    assert in_braking_set(model.braking_set, 2, angles, rates, tol=1e-6).all()  # the solver's own values


@st.composite
def rigs_and_states(draw):
    """1-4 cameras, any mount, any field of view, tight asymmetric bounds, and a moving state
    inside the braking set (one a plan of this package can leave the cameras in)."""
    m = draw(st.integers(1, 4))
    lo = draw(st.floats(0.05, 0.6))
    hi = draw(st.floats(0.05, 0.6))
    accel = draw(st.floats(1.0, 12.0))
    rig = cc.CameraRig(
        [[draw(st.floats(-20, 20)), 100.0, draw(st.floats(-20, 20))] for _ in range(m)],
        [[draw(st.floats(-np.pi / 2, np.pi / 2)), draw(st.floats(-np.pi, np.pi))] for _ in range(m)],
        (draw(st.floats(0.02, 2.0)), draw(st.floats(0.02, 2.0))),
        np.array([[(-lo, hi), (-hi, lo)]] * m),
        draw(st.floats(2.0, 12.0)),
        np.array([[(-accel, 0.7 * accel), (-0.8 * accel, accel)]] * m),
    )
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    rows = braking_set_rows(rig, DT)
    for _ in range(200):  # a state the controller could be in: moving, inside the braking set
        angles = rng.uniform(rig.angle_limits[..., 0], rig.angle_limits[..., 1])
        rates = rng.uniform(rig.rate_limits[..., 0], rig.rate_limits[..., 1]) * rng.uniform(0, 0.5)
        # step 1, after the current (zero) acceleration, in the braking set: a valid plan exists
        if in_braking_set(rows, m, (angles + DT * rates)[:, None], rates[:, None]).all():
            break
    else:
        angles, rates = np.zeros((m, 2)), np.zeros((m, 2))
    return rig, cc.CameraState(angles, rates, np.zeros((m, 2))), rng


#: Where an object of the property tests is: anywhere under the cameras, directly above or below
#: one, at its height, crossing its azimuth ±π (behind it), 1e-9 from it, at it, 1e9 away.
PLACES = ("scene", "above", "below", "level", "behind", "tiny", "at", "far")


def place_objects(rig, rng, kinds, p):
    """(n, p, 3) positions, object j placed as ``kinds[j]`` (:data:`PLACES`) near a random camera."""
    t = DT * np.arange(p)[:, None]
    out = []
    for kind in kinds:
        cam = rig.positions[rng.integers(rig.m)]
        step = rng.normal(0.0, 30.0, 3)
        if kind == "scene":
            pos = rng.normal([0.0, 40.0, 0.0], [25.0, 5.0, 25.0]) + step * t
        elif kind in ("above", "below"):
            pos = cam + [0.0, rng.uniform(1.0, 60.0) * (1 if kind == "above" else -1), 0.0] + 0 * t
        elif kind == "level":
            pos = cam + np.array([step[0], 0.0, step[2]]) * (1 + t)
        elif kind == "behind":  # x behind the camera, z through 0: world azimuth through ±π
            pos = cam + np.array([-rng.uniform(5.0, 50.0), 0.0, 0.0]) + np.array([0.0, 0.0, 40.0]) * (t - t[p // 2])
        elif kind == "tiny":
            pos = cam + 1e-9 * rng.normal(size=3) + 0 * t
        elif kind == "at":
            pos = cam + 0 * t
        else:
            pos = cam + 1e9 * rng.normal(size=3) / 1.7 + step * t
        out.append(pos)
    return np.array(out).reshape(len(kinds), p, 3)


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rigs_and_states(),
    st.lists(st.sampled_from(PLACES), min_size=1, max_size=6),
    st.sampled_from([0.001, 0.05, 0.3]),
    st.sampled_from([0, 3]),
)
def test_every_plan_leaves_a_state_with_a_valid_plan(case, kinds, budget, work):
    """Whatever the rig, the objects and the budget (down to 1 ms): the plan meets the kinematics
    and the bounds to 1e-6, every look it claims is real geometry, it ends in the braking set, and
    from the state it reaches at every step the previous plan shifted and extended by braking is
    valid again."""
    rig, state, rng = case
    p = 20
    obj = place_objects(rig, rng, kinds, p)
    weights = rng.lognormal(0.0, 2.0, (len(kinds), p))
    plan = cc.plan(rig, state, obj, weights, DT, time_limit=budget, work_limit=work)
    assert_plan_valid(plan, rig, state, obj, DT)
    assert not np.any(plan.looks & ~plan.sees)
    assert plan.objective == pytest.approx(paper_value(plan.sees, weights))
    assert in_braking_set(braking_set_rows(rig, DT), rig.m, plan.angles[:, -1:], plan.rates[:, -1:], 1e-6).all()
    for e in range(1, p):
        nxt = plan.state_at(e)
        acc = shifted_accels(rig, plan, e, DT)
        a, r = cc.integrate(nxt, acc, DT)
        assert cc.kinematic_violation(rig, nxt, a, r, acc, DT) <= 1e-6, e


@pytest.mark.parametrize("mode", ["paper", "improved"])
@pytest.mark.parametrize(
    "cameras",
    [
        {"angle_limit": 0.3, "accel_limit": 6.0, "rate_limit": 10.0},
        {"angle_limit": 0.15, "accel_limit": 2.0, "rate_limit": 10.0, "count": 3},
    ],
)
def test_a_long_closed_loop_on_a_tight_rig_never_reaches_a_hopeless_state(mode, cameras):
    sc = Scenario(
        run={"steps": 600}, cameras=cameras, planner={"mode": mode, "realtime": True}, solver={"work_limit": 5}
    )
    for seed in (0, 1):
        run = simulate(sc, 8, seed)  # a ValueError here would be a state the controller produced
        assert len(run.cycles) == -(-600 // sc.cycle_execute)
        angles = run.trajectory["camera_angles"]
        assert np.all(np.abs(angles) <= cameras["angle_limit"] + 1e-6)
