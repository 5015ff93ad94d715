"""The tour across cycles (``rust/src/tour.rs``, its Python twin, ``tour.tour_arrivals`` /
``tour_boosted`` and the improved mode's ``tour_boost``)."""

import numpy as np
import pytest
from checks import assert_plan_valid
from hypothesis import given, settings
from hypothesis import strategies as st

import camcoord_rs as cc
from camcoord_rs.options import ImprovedPolicy
from camcoord_rs.scenario import Scenario
from camcoord_rs.sim import PaperWorld
from camcoord_rs.tour import TOUR_DUE, TOUR_SLACK, TOUR_STEPS, tour_arrivals, tour_boosted
from scenarios import examples, objects_near, paper_rig

DT = 0.02


def instance(m, n, steps, seed):
    """A rig, a camera state, the objects' angles over the tour and random deadlines."""
    rig = paper_rig(m, seed=seed)
    rng = np.random.default_rng(seed)
    state = cc.CameraState(rng.uniform(-1, 1, (m, 2)), rng.uniform(-8, 8, (m, 2)), np.zeros((m, 2)))
    pos = objects_near(rig, n, steps, seed=seed + 1)
    angles = cc.local_angles(rig, pos, theta0=state.angles[:, 1])
    due = rng.integers(0, steps + 20, n)  # some past the tour
    todo = rng.random(n) < 0.8
    return rig, state, angles, due, todo


def lateness(reach, due):
    """What the or-opt search lowers: steps past due, plus a thousandth of every arrival."""
    got = reach >= 0
    return np.maximum(reach[got] - due[got], 0).sum() + 1e-3 * reach[got].sum()


# odd shapes: one camera, no objects, one object, one step
@pytest.mark.parametrize("m,n,steps", [(1, 1, 1), (2, 0, 10), (1, 7, 40), (2, 13, 100), (3, 5, 17)])
@pytest.mark.parametrize("sweeps", [0, 1, 2])
def test_the_rust_tour_and_its_python_twin_agree(m, n, steps, sweeps):
    rig, state, angles, due, todo = instance(m, n, steps, seed=10 * m + n)
    rust = tour_arrivals(rig, state, angles, due, todo, DT, sweeps=sweeps, backend="rust")
    twin = tour_arrivals(rig, state, angles, due, todo, DT, sweeps=sweeps, backend="numpy")
    assert rust.dtype == twin.dtype == np.int64 and rust.shape == (n,)
    np.testing.assert_array_equal(rust, twin)
    assert np.all(rust[~todo] == -1)


@settings(max_examples=examples(40), deadline=None)
@given(m=st.integers(1, 3), n=st.integers(1, 15), seed=st.integers(0, 10_000))
def test_the_search_never_makes_a_tour_later_and_visits_the_same_objects(m, n, seed):
    rig, state, angles, due, todo = instance(m, n, 100, seed)
    plain = tour_arrivals(rig, state, angles, due, todo, DT, sweeps=0)
    searched = tour_arrivals(rig, state, angles, due, todo, DT, sweeps=2)
    np.testing.assert_array_equal(plain >= 0, searched >= 0)
    assert lateness(searched, due) <= lateness(plain, due) + 1e-9
    # only objects to do are visited
    assert np.all(searched[~todo] == -1)


def test_the_first_visit_takes_the_flat_out_slew_time():
    # one camera at rest, one object 0.5 rad away in elevation: flat out (10 rad/s, 100 rad/s²) to
    # within half the half view (0.0654 rad) takes √(2 · 0.4346 / 100) = 0.0932 s, 5 steps
    rig = cc.CameraRig([[0.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]], (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)
    state = cc.CameraState.zeros(1)
    angles = np.zeros((1, 1, 50, 2))
    angles[..., 0] = 0.5
    reach = tour_arrivals(rig, state, angles, np.array([30]), np.array([True]), DT)
    assert reach.tolist() == [5]


def test_tour_arrivals_names_its_bad_arguments():
    rig, state, angles, due, todo = instance(2, 3, 20, seed=1)
    with pytest.raises(ValueError, match="angles"):
        tour_arrivals(rig, state, angles[:, :, :0], due, todo, DT)
    with pytest.raises(ValueError, match="due"):
        tour_arrivals(rig, state, angles, due.astype(float), todo, DT)
    with pytest.raises(ValueError, match="due"):
        tour_arrivals(rig, state, angles, due[:2], todo, DT)
    with pytest.raises(ValueError, match="todo"):
        tour_arrivals(rig, state, angles, due, todo.astype(int), DT)
    with pytest.raises(ValueError, match="dt"):
        tour_arrivals(rig, state, angles, due, todo, 0.0)
    with pytest.raises(ValueError, match="sweeps"):
        tour_arrivals(rig, state, angles, due, todo, DT, sweeps=-1)
    with pytest.raises(ValueError, match="backend"):
        tour_arrivals(rig, state, angles, due, todo, DT, backend="fortran")
    one_way = cc.CameraRig(rig.positions, rig.mount, rig.fov, 5 * np.pi, np.array([[[0.0, 10.0]] * 2] * 2), 100.0)
    with pytest.raises(ValueError, match="rate_limits"):  # a camera that can turn one way only
        tour_arrivals(
            one_way, cc.CameraState(np.zeros((2, 2)), np.ones((2, 2)), np.zeros((2, 2))), angles, due, todo, DT
        )


def test_the_policy_checks_the_tour_options():
    for kwargs, name in [({"tour_boost": 0.0}, "tour_boost"), ({"tour_boost": np.inf}, "tour_boost")]:
        with pytest.raises(ValueError, match=name):
            ImprovedPolicy(**kwargs)
    # the defaults (docs/tracking.md, "Levers")
    assert (ImprovedPolicy().tour_boost, TOUR_SLACK, TOUR_STEPS, TOUR_DUE) == (2.0, 10.0, 100, 10.0)
    rig = cc.CameraRig([[0.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]], (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)
    pos, lam = np.zeros((1, 10, 3)), np.ones((1, 10))
    for kwargs, name in [({"slack": -1.0}, "slack"), ({"due_level": 0.0}, "due_level")]:
        with pytest.raises(ValueError, match=name):
            tour_boosted(rig, cc.CameraState.zeros(1), pos, lam, np.zeros(0, int), 5, DT, **kwargs)


def test_the_tour_boosts_the_objects_due_soon_that_it_reaches_within_the_horizon():
    # one camera; four still objects near it, forecast λ_max rising at different rates
    rig = cc.CameraRig([[0.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]], (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)
    state = cc.CameraState.zeros(1)
    steps = 100
    pos = np.zeros((4, steps, 3))
    pos[:, :, 0] = [[5.0], [10.0], [-5.0], [-10.0]]  # 0.05–0.1 rad off the nadir, all within reach
    crossing = np.array([8, 40, 0, 20])  # object 2 is past due already
    lam = np.where(np.arange(steps)[None, :] >= crossing[:, None], 11.0, 5.0)
    searched = np.array([3])
    boosted = tour_boosted(rig, state, pos, lam, searched, 30, DT, slack=10.0)
    # 0: due at 8, in view now (within half the half view), 8 steps to spare; 1: due at 40, more than
    # 10 to spare; 2: past due (the search's); 3: searched
    assert boosted.tolist() == [True, False, False, False]
    every = tour_boosted(rig, state, pos, lam, searched, 30, DT, slack=np.inf)
    assert every.tolist() == [True, True, False, False]
    # a window shorter than the way to object 1 leaves it out
    short = tour_boosted(rig, state, pos, lam, searched, 1, DT, slack=np.inf)
    assert short.tolist() == [True, False, False, False]
    for bad in (np.array([4]), np.array([-1]), np.array([0.5]), np.array([[0]])):
        with pytest.raises(ValueError, match="searched"):
            tour_boosted(rig, state, pos, lam, bad, 30, DT)


def run(policy, steps=30, n=6, seed=4, check=True):
    sc = Scenario(run={"steps": steps})
    world = PaperWorld(sc, n, seed=seed)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (n, 1, 1)), sc.run.dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, sc.run.dt, mode="improved", realtime=True, work_limit=5, policy=policy)
    weights = []
    for _ in range(sc.run.steps):
        if ctrl.replan_due:
            start = ctrl.state
            plan = ctrl.replan()
            if check:
                assert_plan_valid(plan, world.rig, start, ctrl.last_problem[1], sc.run.dt)
            weights.append((ctrl.last_problem[2], ctrl.last_targets.objects))
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
    return weights


def test_every_plan_with_the_tour_is_valid_and_only_the_tour_changes_the_weights(monkeypatch):
    import camcoord_rs.horizon as horizon

    picked = []

    def spy(*args, **kwargs):  # every object the tour reaches within the horizon, whatever its slack
        picked.append(tour_boosted(*args, **{**kwargs, "slack": np.inf}))
        return picked[-1]

    plain = run(ImprovedPolicy(tour_boost=1.0))
    monkeypatch.setattr(horizon, "tour_boosted", spy)
    toured = run(ImprovedPolicy(tour_boost=3.0))
    assert len(picked) == len(toured) and any(b.any() for b in picked)  # every cycle, and it boosted some
    # the first cycle plans from the same state as without the tour: its weights are the plain
    # ones, times 3 exactly on the targets (means, search and sweep points) of the objects picked
    (w_plain, objects), (w_toured, objects_toured) = plain[0], toured[0]
    np.testing.assert_array_equal(objects, objects_toured)
    np.testing.assert_allclose(w_toured, w_plain * np.where(picked[0][objects], 3.0, 1.0)[:, None], rtol=1e-12)

    # with tour_boost 1 no tour is planned at all
    def no_tour(*args, **kwargs):
        raise AssertionError("tour planned with tour_boost 1")

    monkeypatch.setattr(horizon, "tour_boosted", no_tour)
    run(ImprovedPolicy(tour_boost=1.0), steps=10, check=False)
