"""Every plan is kinematically valid and every ``sees`` is real geometry — solver or fallback."""

import time

import numpy as np
import pytest
from checks import assert_plan_valid, kinematically_feasible, paper_value
from highs_stand_in import HighsStandIn, stand_in_for_highs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import camcoord_rs as cc
import camcoord_rs.neighbourhood as neighbourhood
import camcoord_rs.planner as planner
from scenarios import examples, objects_near, paper_rig, weights_for

DT = 0.02


@st.composite
def instances(draw):
    m = draw(st.integers(1, 3))
    n = draw(st.integers(0, 5))
    p = draw(st.integers(2, 20))
    seed = draw(st.integers(0, 10_000))
    rig = paper_rig(m, seed=seed, fov=draw(st.sampled_from([np.pi / 12, np.pi / 6, 0.05])))
    rng = np.random.default_rng(seed)
    rates = rng.uniform(-10, 10, (m, 2)) * draw(st.sampled_from([0.0, 0.3, 1.0]))
    accels = rng.uniform(-100, 100, (m, 2)) * draw(st.sampled_from([0.0, 1.0]))
    angles = rng.uniform(-2, 2, (m, 2))
    state = cc.CameraState(angles, rates, accels)
    return rig, state, objects_near(rig, n, p, seed=seed), weights_for(n, p, seed=seed)


@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_every_plan_satisfies_kinematics_bounds_and_geometry(instance):
    rig, state, objects, weights = instance
    p = objects.shape[1]
    try:
        plan = cc.plan(rig, state, objects, weights, DT, time_limit=0.5)
    except ValueError as exc:
        # only when no plan can exist at all (an independent LP over the kinematics agrees)
        assert "no kinematically valid plan exists" in str(exc)
        assert not kinematically_feasible(rig, state, p, DT)
        return
    assert_plan_valid(plan, rig, state, objects, DT)
    assert plan.objective == pytest.approx(paper_value(plan.sees, weights))
    # planned looks are real looks
    assert not np.any(plan.looks & ~plan.sees)


def test_plan_objective_matches_solver_and_sees_cover_looks():
    rig = paper_rig(2)
    obj = objects_near(rig, 6, 30, seed=1)
    w = weights_for(6, 30, seed=1)
    plan = cc.plan(rig, cc.CameraState.zeros(2), obj, w, DT, time_limit=20, mip_rel_gap=0.0, greedy=False, reach=False)
    assert plan.status == "optimal" and plan.source == "solver"
    assert plan.objective >= plan.solver_objective - 1e-6
    assert plan.gap == pytest.approx(0.0, abs=1e-9)
    assert plan.looks.any()
    # with the starts, one that earns the optimum comes back instead of the solver's copy of it
    started = cc.plan(rig, cc.CameraState.zeros(2), obj, w, DT, time_limit=20, mip_rel_gap=0.0)
    assert started.status == "optimal"
    assert started.objective >= plan.solver_objective - 1e-6


def test_fallback_when_solver_fails_is_the_braking_plan(monkeypatch):
    rig = paper_rig(2)
    obj = objects_near(rig, 4, 30)
    w = weights_for(4, 30)
    state = cc.CameraState(np.zeros((2, 2)), np.array([[9.0, -9.0], [5.0, 0.0]]), np.array([[50.0, 0.0], [0, -100]]))

    def broken(*args, **kwargs):
        return planner.SolverResult("error: simulated crash", None, np.nan, np.nan, np.inf, 0.0)

    monkeypatch.setattr(planner, "solve_model", broken)
    greedy = cc.plan(rig, state, obj, w, DT)  # a start (greedy or look search) is the better fallback
    assert greedy.status.startswith("fallback:error")
    assert greedy.source in ("warm_start:greedy", "warm_start:reach", "fallback")
    assert_plan_valid(greedy, rig, state, obj, DT)
    plan = cc.plan(rig, state, obj, w, DT, greedy=False, reach=False)
    assert plan.status.startswith("fallback:error")
    assert plan.source == "fallback"
    assert_plan_valid(plan, rig, state, obj, DT)
    assert np.allclose(plan.rates[:, -1], 0.0)  # brought to rest within the horizon
    assert not plan.looks.any()


def test_hold_plan_when_at_rest_and_no_solution():
    rig = paper_rig(1)
    plan_accels = cc.braking_plan_accels(rig, cc.CameraState.zeros(1), 10, DT)
    assert np.array_equal(plan_accels, np.zeros((1, 10, 2)))


def test_tiny_time_limit_still_returns_a_valid_plan():
    rig = paper_rig(2)
    obj = objects_near(rig, 20, 30, seed=4)
    w = weights_for(20, 30)
    state = cc.CameraState(np.zeros((2, 2)), np.full((2, 2), 3.0), np.zeros((2, 2)))
    plan = cc.plan(rig, state, obj, w, DT, time_limit=1e-4)
    assert plan.status in ("time_limit",) or plan.status.startswith("fallback:")
    assert_plan_valid(plan, rig, state, obj, DT)


def test_state_from_which_no_plan_exists_is_a_clear_error():
    rig = paper_rig(1)
    obj, w = objects_near(rig, 2, 10), weights_for(2, 10)
    state = cc.CameraState(np.zeros((1, 2)), np.array([[9.9, 0.0]]), np.array([[100.0, 0.0]]))  # rate 11.9 at step 1
    with pytest.raises(ValueError, match="state: no kinematically valid plan exists.*rate on axis phi"):
        cc.plan(rig, state, obj, w, DT)
    near_edge = cc.CameraState(np.array([[5 * np.pi - 0.01, 0.0]]), np.array([[10.0, 0.0]]), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="angle on axis phi"):
        cc.plan(rig, near_edge, obj, w, DT)


def test_object_at_a_camera_is_never_a_look_for_that_camera():
    rig = paper_rig(2)
    obj = objects_near(rig, 3, 10)
    obj[0, :] = rig.positions[0]  # sits on camera 0 the whole horizon
    w = weights_for(3, 10)
    model = cc.build_milp(rig, cc.CameraState.zeros(2), obj, w, DT)
    b = model.layout.b(0, 0, np.arange(10))
    assert np.all(model.col_upper[b] == 0)
    assert np.all(np.isfinite(model.row_upper)) and np.all(np.isfinite(model.a_value))
    plan = cc.plan(rig, cc.CameraState.zeros(2), obj, w, DT, time_limit=2)
    assert not plan.sees[0, 0].any()
    assert_plan_valid(plan, rig, cc.CameraState.zeros(2), obj, DT)


def test_moving_cameras_plan_is_valid():
    rig = paper_rig(2)
    obj = objects_near(rig, 4, 15)
    cams = rig.positions[:, None, :] + np.linspace(0, 10, 15)[None, :, None] * np.array([1.0, 0, 0])
    plan = cc.plan(rig, cc.CameraState.zeros(2), obj, weights_for(4, 15), DT, time_limit=2, camera_positions=cams)
    assert_plan_valid(plan, rig, cc.CameraState.zeros(2), obj, DT, camera_positions=cams)


def test_mps_export_round_trips(tmp_path):
    import highspy

    rig = paper_rig(1)
    model = cc.build_milp(rig, cc.CameraState.zeros(1), objects_near(rig, 2, 5), weights_for(2, 5), DT)
    path = model.write_mps(tmp_path / "cycle.mps")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(path))
    lp = h.getLp()
    assert (lp.num_col_, lp.num_row_) == (model.num_col, model.num_row)


def test_the_solver_is_loaded_with_the_package_not_inside_the_first_budget():
    """Importing highspy takes ~0.15 s; done on first use, the first plan() call of a process
    spent it inside its time limit (310-323 ms for 0.3 s, measured). A fresh interpreter shows
    whether importing the package already loaded it."""
    import subprocess
    import sys

    code = "import sys, camcoord_rs; print('highspy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"


def test_time_limit_bounds_the_whole_call(monkeypatch):
    """The solver gets the budget minus what preprocessing used (and a reserve to finish)."""
    seen = {}
    real = planner.solve_model

    def spy(model, time_limit, *args, **kwargs):
        seen["limit"] = time_limit
        return real(model, time_limit, *args, **kwargs)

    monkeypatch.setattr(planner, "solve_model", spy)
    monkeypatch.setattr(neighbourhood, "solve_model", spy)  # a 0.3 s budget searches neighbourhoods
    rig = paper_rig(2)
    # reach=False: the look search's 85 % of the budget, overrun on a loaded machine, once left the
    # solver no time at all (not called, nothing to check); the greedy's share is cut short by the clock
    cc.plan(
        rig, cc.CameraState.zeros(2), objects_near(rig, 10, 30), weights_for(10, 30), DT, time_limit=0.3, reach=False
    )
    assert 0 < seen["limit"] <= 0.3 - planner.FINISH_RESERVE


def test_a_start_the_solver_does_not_beat_is_returned_with_its_own_trajectory():
    """The solver given an optimal start returns a solution worth no more; the start's own
    trajectory is then kept (its looks are centred; the solver's continuous values sit on the
    views' edges, where in closed loop prediction errors turn looks into misses)."""
    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    kept = 0
    for seed in range(4):
        obj, w = objects_near(rig, 6, 12, seed=seed), weights_for(6, 12, seed=seed)
        best = cc.plan(rig, state, obj, w, DT, time_limit=30, mip_rel_gap=0.0, greedy=False, reach=False)
        assert best.status == "optimal"
        again = cc.plan(
            rig,
            state,
            obj,
            w,
            DT,
            time_limit=30,
            mip_rel_gap=0.0,
            greedy=False,
            reach=False,
            warm_starts={"mine": best.accels},
        )
        assert again.status == "optimal"
        assert again.objective >= best.objective - 1e-9
        if again.objective <= best.objective + 1e-9:
            # the start, or the braking plan when that already earns as much (tried first)
            assert again.source in ("warm_start:mine", "fallback")
            if again.source == "warm_start:mine":
                np.testing.assert_array_equal(again.accels, best.accels)
                kept += 1
        else:
            assert again.source == "solver"
    assert kept >= 1


def test_warm_start_is_kept_when_it_earns_more_and_handed_to_the_solver():
    rig = paper_rig(2)
    obj, w = objects_near(rig, 8, 30, seed=2), weights_for(8, 30, seed=2)
    state = cc.CameraState.zeros(2)
    good = cc.plan(rig, state, obj, w, DT, time_limit=20, mip_rel_gap=0.0)
    # with no time to improve on it, the warm start comes back as the plan
    again = cc.plan(rig, state, obj, w, DT, time_limit=0.012, warm_starts={"previous": good.accels})
    assert again.objective >= good.objective - 1e-9
    assert again.source in ("solver", "warm_start:previous")
    assert_plan_valid(again, rig, state, obj, DT)
    # an invalid warm start (accelerations beyond the limits are clipped; a wrong shape is an error)
    with pytest.raises(ValueError, match="warm_starts"):
        cc.plan(rig, state, obj, w, DT, warm_starts={"bad": np.zeros((2, 5, 2))})


def test_realtime_horizon_warm_starts_from_the_shifted_plan():
    from camcoord_rs.horizon import shifted_accels

    rig = paper_rig(2)
    obj, w = objects_near(rig, 5, 30, seed=3), weights_for(5, 30, seed=3)
    first = cc.plan(rig, cc.CameraState.zeros(2), obj, w, DT, time_limit=5)
    acc = shifted_accels(rig, first, 15, DT)
    assert acc.shape == (2, 30, 2)
    np.testing.assert_array_equal(acc[:, :14], first.accels[:, 15:-1])
    # the shifted plan is a valid trajectory from the state the first plan reaches
    start = first.state_at(15)
    angles, rates = cc.integrate(start, acc, DT)
    assert cc.kinematic_violation(rig, start, angles, rates, acc, DT) <= 1e-6
    np.testing.assert_allclose(angles[:, :15], first.angles[:, 15:], atol=1e-9)


def test_planned_looks_keep_their_margin_inside_the_view():
    rig = paper_rig(2)
    obj, w = objects_near(rig, 6, 30, seed=4), weights_for(6, 30, seed=4)
    state = cc.CameraState.zeros(2)
    lm = np.full((2, 6, 30), 0.05)
    plan = cc.plan(rig, state, obj, w, DT, time_limit=10, look_margin=lm)
    assert plan.looks.any()
    angles = cc.local_angles(rig, obj, theta0=state.angles[:, 1])
    for i, j, k in zip(*np.nonzero(plan.looks)):
        eps = np.abs(angles[i, j, k] - plan.angles[i, k])
        assert np.all(eps <= rig.fov[i] / 2 - 0.05 + 1e-6), (i, j, k, eps)
    assert_plan_valid(plan, rig, state, obj, DT)


@settings(max_examples=examples(15), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_greedy_plan_is_kinematically_valid(instance):
    from camcoord_rs.starts import greedy_accels

    rig, state, objects, weights = instance
    if objects.shape[0] == 0 or not kinematically_feasible(rig, state, objects.shape[1], DT):
        return
    model = cc.build_milp(rig, state, objects, weights, DT)
    acc = greedy_accels(model, rig, state, weights, DT, 1e-6, restarts=5)
    angles, rates = cc.integrate(state, acc, DT)
    # near an angle bound the greedy stops steering and brakes; braking can only fail where
    # the state itself is hopeless, which is excluded above
    assert cc.kinematic_violation(rig, state, angles, rates, acc, DT) <= 1e-6


def test_braking_near_an_angle_bound_decelerates_hard_enough_to_stay_inside():
    """From the closed-loop state that once broke the fallback: rate -3.27 rad/s, 0.05 rad from the
    bound, current acceleration +100. Stopping the rate in one step overshoots the bound;
    the braking plan must keep decelerating at full strength instead."""
    rig = paper_rig(1)
    state = cc.CameraState(np.array([[-15.6573, 0.0]]), np.array([[-3.2665, 0.0]]), np.array([[100.0, 0.0]]))
    acc = cc.braking_plan_accels(rig, state, 30, DT)
    angles, rates = cc.integrate(state, acc, DT)
    assert cc.kinematic_violation(rig, state, angles, rates, acc, DT) <= 1e-9
    assert kinematically_feasible(rig, state, 30, DT)


def test_a_camera_wound_up_near_its_azimuth_bound_still_plans_looks():
    """Regression: the greedy's fastest trajectories used to give up when flat-out acceleration
    for the whole horizon would cross an angle bound, so a camera whose azimuth had wound up past
    ~11 rad (bound 5π) planned nothing; at 35 objects the solver found nothing in 0.3 s either,
    and the cameras froze for good."""
    from camcoord_rs import bench
    from camcoord_rs.candidates import plan_value
    from camcoord_rs.geometry import in_view_of_angles
    from camcoord_rs.kinematics import integrate
    from camcoord_rs.starts import greedy_accels

    i = bench.make_inputs(2, 20, 30, seed=0)
    wound = cc.CameraState(np.array([[0.3, 11.2], [0.5, -11.7]]), np.zeros((2, 2)), np.zeros((2, 2)))
    model = cc.build_milp(i.rig, wound, i.positions, i.weights, DT)

    def value(accels):
        angles, rates = integrate(wound, accels, DT)
        assert np.all(np.abs(angles) <= 5 * np.pi) and np.all(np.abs(rates) <= 10.0 + 1e-9)
        return plan_value(in_view_of_angles(i.rig, model.angles, model.viewable, angles), i.weights)

    hold = value(np.zeros((2, 30, 2)))  # what the frozen cameras saw of objects passing by
    for backend in ("rust", "numpy"):
        accels = greedy_accels(model, i.rig, wound, i.weights, DT, 1e-6, backend=backend, restarts=0)
        assert np.abs(accels).max(axis=(1, 2)).min() > 0, backend  # both cameras move
        assert value(accels) > 1.5 * hold, backend
    plan = cc.plan(i.rig, wound, i.positions, i.weights, DT, time_limit=0.3)
    assert_plan_valid(plan, i.rig, wound, i.positions, DT)
    assert plan.source != "fallback" and plan.objective > 0


def test_changing_the_thread_count_between_calls_still_solves():
    """Regression: HiGHS keeps one task scheduler per calling thread with the first solve's thread
    count and fails every later solve asking for another (kNotset, no solution), so a second call
    with other ``threads`` silently returned a fallback plan."""
    rig = paper_rig(2)
    obj = objects_near(rig, 3, 10, seed=4)
    w = weights_for(3, 10)
    state = cc.CameraState.zeros(2)
    for threads in (None, 1, 2, 1):
        plan = cc.plan(rig, state, obj, w, DT, time_limit=10, threads=threads, greedy=False)
        assert plan.status == "optimal", threads


def test_neighbourhood_search_with_glpk_is_refused():
    rig = paper_rig(1)
    obj = objects_near(rig, 2, 6)
    with pytest.raises(ValueError, match="neighbourhood.*highs"):
        cc.plan(rig, cc.CameraState.zeros(1), obj, weights_for(2, 6), DT, solver="glpk", neighbourhood=True)


def test_a_solver_that_overruns_its_time_limit_is_not_waited_for(monkeypatch):
    """HiGHS checks its clock only between long steps; a solve still running a little after its
    limit is dropped and the best start is returned, so the call keeps its budget."""

    class Slow(HighsStandIn):
        def run(self):
            time.sleep(1.0)  # a root LP that does not look at the clock
            return super().run()

    stand_in_for_highs(monkeypatch, Slow)
    rig = paper_rig(2)
    obj, w = objects_near(rig, 6, 30), weights_for(6, 30)
    state = cc.CameraState.zeros(2)
    t0 = time.perf_counter()
    # reach=False: the look search would take most of the 0.3 s, and on a slow machine leave the
    # solver no time to start at all (status "fallback:skipped: ..."), which is not what is tested here
    plan = cc.plan(rig, state, obj, w, DT, time_limit=0.3, neighbourhood=False, reach=False)
    assert time.perf_counter() - t0 < 0.8  # well before the slow solve could have answered
    assert plan.status == "fallback:deadline" and plan.source == "warm_start:greedy"
    assert_plan_valid(plan, rig, state, obj, DT)
    # a start's looks are the ones it was handed to the solver with: real ones, inside the views
    assert plan.looks.any() and not (plan.looks & ~plan.sees).any()


def test_a_dropped_solve_is_stopped_not_left_running(monkeypatch):
    """A solve dropped at the deadline is interrupted, so it does not go on taking the CPU the
    next cycle needs: here HiGHS is told a 30 s limit on an instance it cannot finish, and must
    still return soon after the plan's 0.3 s."""

    class LongLimit(HighsStandIn):
        def setOptionValue(self, key, value):
            return self.h.setOptionValue(key, 30.0 if key == "time_limit" else value)

    made = stand_in_for_highs(monkeypatch, LongLimit)
    rig = paper_rig(2)
    obj, w = objects_near(rig, 20, 30, seed=3), weights_for(20, 30)
    state = cc.CameraState.zeros(2)
    t0 = time.perf_counter()
    plan = cc.plan(rig, state, obj, w, DT, time_limit=0.3, neighbourhood=False, reach=False)  # reach: as above
    assert plan.status in ("deadline", "fallback:deadline")
    assert_plan_valid(plan, rig, state, obj, DT)
    assert len(made) == 1
    waited = time.perf_counter()
    while not made[0].returned and time.perf_counter() - waited < 5.0:
        time.sleep(0.01)
    assert made[0].returned and made[0].returned[0] - t0 < 1.0


@pytest.mark.parametrize("to_thread", [False, True], ids=["to_the_process", "to_another_thread"])
def test_ctrl_c_during_a_long_solve_stops_it_at_once(monkeypatch, to_thread):
    """Ctrl-C while HiGHS runs a 30 s solve: the KeyboardInterrupt reaches the caller within a
    fraction of a second when the machine is idle (seconds under load), and the solve is stopped
    (not left to run its 30 s on a solver thread, which the interpreter would then wait for at
    exit). The kernel may hand the signal to any thread; handed to one other than the main
    thread, Python raises it only when the main thread runs again, so the plan must not sleep
    through the whole solve."""
    import os
    import signal
    import threading

    sent = []

    def send():
        sent.append(time.perf_counter())
        if to_thread:  # to this timer thread itself
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)
        else:
            os.kill(os.getpid(), signal.SIGINT)

    # a real SIGINT, 0.3 s into the solve (not into the model building)
    ctrl_c = threading.Timer(0.3, send)

    class CtrlC(HighsStandIn):
        def run(self):
            ctrl_c.start()
            return super().run()

    made = stand_in_for_highs(monkeypatch, CtrlC)
    # Python's own Ctrl-C handler: a process started in the background by a non-interactive shell
    # (nohup …&, some CI runners) inherits SIGINT ignored, and then no KeyboardInterrupt ever comes
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    rig = paper_rig(2)
    obj, w = objects_near(rig, 20, 30, seed=3), weights_for(20, 30)
    try:
        t0 = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            cc.plan(
                rig,
                cc.CameraState.zeros(2),
                obj,
                w,
                DT,
                time_limit=30.0,
                greedy=False,
                reach=False,
                neighbourhood=False,
            )
        raised = time.perf_counter()
    finally:
        ctrl_c.cancel()
        signal.signal(signal.SIGINT, before)
    # Timed from the signal, not from the call: building the model takes longer on a loaded machine.
    # Once asked to stop, HiGHS answers where it next polls its callbacks, which under load (two
    # busy processes on this 2-core machine) took up to 2.5 s; a solve left to run would take 30 s.
    assert len(sent) == 1 and raised - sent[0] < 5.0
    assert raised - t0 < 15.0
    assert len(made) == 1 and made[0].returned and made[0].returned[0] <= raised


def test_a_dropped_solve_still_returns_the_solutions_it_found(monkeypatch):
    """HiGHS solves quickly but then does not return in time: the improving solution it reported
    on the way is the plan."""

    class LateReturn(HighsStandIn):
        def run(self):
            status = self.h.run()
            time.sleep(1.0)  # finished, but answers late
            return status

    stand_in_for_highs(monkeypatch, LateReturn)
    rig = paper_rig(2)
    obj, w = objects_near(rig, 4, 12, seed=2), weights_for(4, 12)
    state = cc.CameraState.zeros(2)
    plan = cc.plan(rig, state, obj, w, DT, time_limit=0.5, greedy=False, reach=False, neighbourhood=False)
    assert plan.status == "deadline" and plan.source == "solver" and plan.objective > 0
    assert_plan_valid(plan, rig, state, obj, DT)


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(1, 4), st.integers(1, 40), st.integers(0, 10_000))
def test_integrate_is_the_step_by_step_recursion_to_the_bit(m, p, seed):
    # integrate's running sums must add exactly what docs/method.md §2's recursion adds, in its order: the
    # closed-loop rows reproduce to the digit only if every trajectory does
    rng = np.random.default_rng(seed)
    state = cc.CameraState(rng.uniform(-3, 3, (m, 2)), rng.uniform(-10, 10, (m, 2)), rng.uniform(-100, 100, (m, 2)))
    accels = rng.uniform(-100, 100, (m, p, 2))
    angles, rates = cc.integrate(state, accels, DT)
    want_angles, want_rates = np.empty((m, p, 2)), np.empty((m, p, 2))
    want_angles[:, 0], want_rates[:, 0] = state.angles, state.rates
    for k in range(p - 1):
        want_angles[:, k + 1] = want_angles[:, k] + DT * want_rates[:, k] + 0.5 * DT * DT * accels[:, k]
        want_rates[:, k + 1] = want_rates[:, k] + DT * accels[:, k]
    assert angles.shape == rates.shape == (m, p, 2)
    np.testing.assert_array_equal(angles, want_angles)
    np.testing.assert_array_equal(rates, want_rates)
