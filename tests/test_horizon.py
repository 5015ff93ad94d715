"""The receding-horizon loop (docs/method.md §7) in closed loop with the paper's world."""

import json

import numpy as np
import pytest
from checks import assert_plan_valid, run_checked_loop

import camcoord_rs as cc
from camcoord_rs.cli import main
from camcoord_rs.experiment import simulate
from camcoord_rs.options import ImprovedPolicy
from camcoord_rs.scenario import Scenario
from camcoord_rs.sim import METRIC_NAMES, PaperWorld, step_metrics
from scenarios import objects_near, paper_rig, weights_for


@pytest.mark.parametrize("mode,realtime", [("paper", False), ("paper", True), ("improved", True), ("improved", False)])
def test_every_cycle_plan_is_valid_and_starts_where_the_last_one_left_off(mode, realtime):
    sc = Scenario(run={"steps": 60}, solver={"time_limit": 0.5})
    run = sc.run
    world = PaperWorld(sc, 6, seed=3)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (6, 1, 1)), run.dt)
    ctrl = cc.RecedingHorizon(
        world.rig, bank, run.dt, run.horizon, run.execute, time_limit=0.5, mode=mode, realtime=realtime
    )
    seen_any = 0
    previous = None
    for _ in range(run.steps):
        if ctrl.replan_due:
            start = ctrl.state
            plan = ctrl.replan()
            assert_plan_valid(plan, world.rig, start, ctrl.last_problem[1], run.dt)  # the cycle's targets
            if previous is not None:
                np.testing.assert_array_equal(plan.angles[:, 0], previous.angles[:, run.execute])
                np.testing.assert_array_equal(plan.rates[:, 0], previous.rates[:, run.execute])
            previous = plan
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(command.angles)
        seen_any += seen.sum()
        ctrl.update(seen, z)
    assert len(ctrl.cycles) == 4
    assert seen_any > 0  # the plans do look at things


def test_controller_rejects_bad_settings():
    sc = Scenario()
    dt = sc.run.dt
    world = PaperWorld(sc, 2, seed=0)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (2, 1, 1)), dt)
    with pytest.raises(ValueError, match="execute"):
        cc.RecedingHorizon(world.rig, bank, dt, horizon=10, execute=10)
    with pytest.raises(ValueError, match="dt"):
        cc.RecedingHorizon(world.rig, bank, 0.05)
    with pytest.raises(ValueError, match="time_limit: must be > 0"):
        cc.RecedingHorizon(world.rig, bank, dt, time_limit=-1)
    with pytest.raises(ValueError, match="pair_gap: unknown key"):
        cc.RecedingHorizon(world.rig, bank, dt, pair_gap=1)
    with pytest.raises(ValueError, match="policy: expected an ImprovedPolicy"):
        cc.RecedingHorizon(world.rig, bank, dt, policy={"late_weight": 0.5})
    with pytest.raises(ValueError, match="run.execute"):
        Scenario(run={"horizon": 5, "execute": 7})


def test_each_mode_executes_its_own_steps_per_cycle_and_real_time_budget():
    """The paper mode executes the paper's e = 15 steps per plan, the improved mode its policy's
    ``execute`` (5 by default); an explicit ``execute`` wins; in real time a cycle's budget is
    e·Δt. The scenario routes run.execute / improved.execute the same way."""
    sc = Scenario()
    dt = sc.run.dt
    world = PaperWorld(sc, 3, seed=0)

    def controller(**kwargs):
        bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (3, 1, 1)), dt)
        return cc.RecedingHorizon(world.rig, bank, dt, realtime=True, **kwargs)

    assert ImprovedPolicy().execute == 5
    for kwargs, e in [
        (dict(), 15),
        (dict(mode="paper", policy=ImprovedPolicy(execute=3)), 15),
        (dict(mode="improved"), 5),
        (dict(mode="improved", policy=ImprovedPolicy(execute=7)), 7),
        (dict(mode="improved", execute=10), 10),
    ]:
        ctrl = controller(**kwargs)
        assert ctrl.execute == e
        assert ctrl.options.time_limit == pytest.approx(e * dt)
        for _ in range(2 * e + 1):
            ctrl.next_command()
        assert len(ctrl.cycles) == 3  # at steps 0, e and 2e
    assert Scenario(planner={"mode": "paper"}).cycle_execute == 15
    assert Scenario(planner={"mode": "improved"}).cycle_execute == 5
    assert Scenario(planner={"mode": "improved"}, run={"execute": 10}, improved={"execute": 4}).cycle_execute == 4
    # a short horizon is fine in the paper mode, which never uses improved.execute
    assert Scenario(planner={"mode": "paper"}, run={"horizon": 4, "execute": 2}).cycle_execute == 2
    with pytest.raises(ValueError, match="improved.execute: must be < run.horizon"):
        Scenario(planner={"mode": "improved"}, run={"horizon": 4, "execute": 2})
    with pytest.raises(ValueError, match="execute: must be >= 1"):
        ImprovedPolicy(execute=0)
    run = simulate(Scenario(planner={"mode": "improved", "realtime": True}, run={"steps": 12}), 3, seed=0)
    assert [c.step for c in run.cycles] == [0, 5, 10]


def test_the_look_search_runs_unless_told_not_to(monkeypatch):
    """solver.reach (RecedingHorizon's reach) decides whether the look search starts the
    solves, in either mode."""
    from camcoord_rs import planner

    calls = []
    real = planner.look_search_args

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "look_search_args", counting)
    for key, mode, runs in (
        (True, "paper", True),
        (True, "improved", True),
        (False, "improved", False),
        (False, "paper", False),
    ):
        calls.clear()
        sc = Scenario(run={"steps": 16}, solver={"time_limit": 0.3, "reach": key}, planner={"mode": mode})
        run = simulate(sc, 3, seed=1)
        assert len(run.cycles) == -(-16 // sc.cycle_execute)  # 2 cycles of 15 steps, 4 of 5
        assert bool(calls) == runs, (key, mode)
    with pytest.raises(Exception, match="solver.reach: expected true or false"):
        Scenario(solver={"reach": "on"})


def test_warm_started_look_searches_go_on_from_the_previous_plans_looks(monkeypatch):
    """Every warm-started cycle after the first hands the look search the previous plan's looks at
    the objects (not at search or sweep points), shifted by the executed steps; without warm
    starts, or without the look search, the search starts afresh."""
    from camcoord_rs import horizon, planner

    starts, plans = [], []
    real_reach, real_plan = planner.look_search_args, horizon.plan

    def recording_reach(*args, **kwargs):
        starts.append(kwargs.get("start"))
        return real_reach(*args, **kwargs)

    def recording_plan(*args, **kwargs):
        plans.append(real_plan(*args, **kwargs))
        return plans[-1]

    monkeypatch.setattr(planner, "look_search_args", recording_reach)
    monkeypatch.setattr(horizon, "plan", recording_plan)
    n = 4
    for realtime, handed in ((True, True), (False, False)):
        starts.clear()
        plans.clear()
        sc = Scenario(
            run={"steps": 21},
            planner={"mode": "improved", "realtime": realtime},
            solver={"work_limit": 5, "time_limit": 0.3},
        )
        run = simulate(sc, n, seed=2)
        assert len(starts) == len(run.cycles) == 5 and starts[0] is None
        if not handed:
            assert all(s is None for s in starts), realtime
            continue
        e = sc.cycle_execute
        for before, start in zip(plans, starts[1:]):
            assert start.dtype == np.bool_ and start.shape[0] == 2
            assert (start[:, :n, :-e] == before.looks[:, :n, e:]).all()
            assert not start[:, n:].any() and not start[:, :, -e:].any()
        assert any(s[:, :n].any() for s in starts[1:]), "the test needs some looks to hand on"
    # without the look search nothing is handed on (and plan refuses a start it cannot use)
    plans.clear()
    sc = Scenario(
        run={"steps": 21}, planner={"mode": "improved", "realtime": True}, solver={"work_limit": 5, "reach": False}
    )
    assert len(simulate(sc, n, seed=2).cycles) == 5


def test_look_searches_sets_how_many_searches_each_cycles_look_search_runs(monkeypatch):
    """solver.look_searches: 0 leaves the default (REALTIME_LOOK_SEARCHES in real time; WORK_SEARCHES
    with a work limit; one per core, look_search_args's threads=0, in the paper's 10 s cycles); n > 0 runs
    n searches either way."""
    from camcoord_rs import planner
    from camcoord_rs.horizon import REALTIME_LOOK_SEARCHES

    threads = []
    real_reach = planner.look_search_args

    def recording_reach(*args, **kwargs):
        threads.append(kwargs.get("threads"))
        return real_reach(*args, **kwargs)

    monkeypatch.setattr(planner, "look_search_args", recording_reach)
    assert REALTIME_LOOK_SEARCHES == 1
    for key, realtime, work, expected in (
        (0, True, 0, 1),
        (2, True, 0, 2),
        (0, True, 3, planner.WORK_SEARCHES),
        (3, True, 3, 3),
        (0, False, 0, 0),
        (1, False, 0, 1),
    ):
        threads.clear()
        sc = Scenario(
            run={"steps": 11},
            planner={"mode": "improved", "realtime": realtime},
            solver={"work_limit": work, "look_searches": key, "time_limit": 0.1},
        )
        run = simulate(sc, 3, seed=1)
        assert threads == [expected] * len(run.cycles), (key, realtime, work)
    with pytest.raises(Exception, match="solver.look_searches"):
        Scenario(solver={"look_searches": -1})
    with pytest.raises(ValueError, match="look_searches"):
        cc.plan(
            paper_rig(),
            cc.CameraState.zeros(2),
            objects_near(paper_rig(), 2, 30),
            weights_for(2, 30),
            0.02,
            look_searches=-1,
        )


def test_a_work_limit_makes_real_time_runs_reproducible_without_the_solver(monkeypatch):
    """solver.work_limit: every cycle's look search runs that many rounds in each of
    WORK_SEARCHES searches, no deadline, and no solver runs; so two runs are the same step for
    step (a real-time run without it stops its search by the clock), and every plan is valid."""
    from camcoord_rs import neighbourhood, planner

    searches = []
    real = planner.look_search_args

    def recording(*args, **kwargs):
        searches.append({k: kwargs[k] for k in ("max_seconds", "max_rounds", "threads")})
        return real(*args, **kwargs)

    def no_solver(*args, **kwargs):
        raise AssertionError("a work-limited cycle ran the solver")

    monkeypatch.setattr(planner, "look_search_args", recording)
    monkeypatch.setattr(planner, "solve_model", no_solver)
    monkeypatch.setattr(neighbourhood, "solve_model", no_solver)
    sc = Scenario(planner={"mode": "improved", "realtime": True}, run={"steps": 40}, solver={"work_limit": 12})
    runs = [simulate(sc, 8, seed=2) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].trajectory["camera_angles"], runs[1].trajectory["camera_angles"])
    assert runs[0].series["max_lambda_max"] == runs[1].series["max_lambda_max"]
    assert {c.status for c in runs[0].cycles} == {"fallback:skipped: work limit"}
    assert searches and all(
        s == dict(max_seconds=np.inf, max_rounds=12, threads=planner.WORK_SEARCHES) for s in searches
    )
    with pytest.raises(ValueError, match="solver.work_limit: must be >= 0"):
        Scenario(solver={"work_limit": -1})


def test_every_work_limited_cycle_plan_is_valid():
    sc = Scenario(run={"steps": 30})
    dt = sc.run.dt
    world = PaperWorld(sc, 5, seed=4)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (5, 1, 1)), dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, dt, mode="improved", realtime=True, work_limit=5)
    run_checked_loop(ctrl, world, sc.run.steps, dt)
    assert len(ctrl.cycles) == 6
    with pytest.raises(ValueError, match="work_limit: must be >= 0"):
        cc.RecedingHorizon(world.rig, bank, dt, work_limit=-2)


def test_metrics_match_hand_computed_values():
    true = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
    est = np.array([[1.0, 0.0, 0.0], [3.0, 4.0, 2.0]])
    cov = np.array([np.diag([1.0, 2.0, 3.0]), np.diag([0.5, 0.5, 0.25])])
    got = step_metrics(true, est, cov)
    assert got["mean_rel_error"] == pytest.approx((1.0 / 1.0 + 2.0 / 6.0) / 2)
    assert got["max_error"] == pytest.approx(2.0)
    assert got["mean_lambda_max"] == pytest.approx((3.0 + 0.5) / 2)
    assert got["max_lambda_max"] == pytest.approx(3.0)
    assert got["tracked_share"] == 1.0  # both λ_max ≤ 10
    # a caller's own λ_max gives the same metrics; one of the wrong shape is refused
    assert step_metrics(true, est, cov, lam=np.array([3.0, 0.5])) == pytest.approx(got)
    with pytest.raises(ValueError, match="lam: need one"):
        step_metrics(true, est, cov, lam=np.array([3.0]))


def test_world_follows_the_paper_spawn_model_and_respawns_at_the_ground():
    sc = Scenario()
    world = PaperWorld(sc, 400, seed=1)
    s = world.states
    assert np.all(s[:, 3] == 0) and np.all(s[:, 5] == -9.8)
    assert np.all((s[:, 4] >= 30) & (s[:, 4] <= 60))
    assert np.var(s[:, 0]) == pytest.approx(20, rel=0.25)
    assert np.var(s[:, 1]) == pytest.approx(15, rel=0.25)
    assert np.all(world.rig.positions[:, 1] == 100)
    landings = 0
    for _ in range(700):
        respawned = world.step()
        assert np.all(world.positions[:, 1] >= 0)
        # a respawned object starts on the ground with a fresh upward velocity
        assert np.all(world.states[respawned, 3] == 0) and np.all(world.states[respawned, 4] >= 30)
        landings += respawned.sum()
    # ballistic flights last 2 v_y / g ≈ 6–12 time units (300–600 steps); the random
    # acceleration walk of docs/method.md §6 (variance 0.1 per step) stretches some of them a lot
    assert landings > 200


def test_run_is_reproducible_and_reports_every_step():
    sc = Scenario(run={"steps": 31}, solver={"time_limit": 1.0})
    a = simulate(sc, 3, seed=5).series
    b = simulate(sc, 3, seed=5).series
    assert a["max_lambda_max"] == b["max_lambda_max"]
    for key in (*METRIC_NAMES, "solve_time", "status", "in_view", "step"):
        assert len(a[key]) == 31
    assert a["step"] == list(range(1, 32))
    assert all(v >= 0 for v in a["mean_rel_error"])
    assert all(mx >= mean for mx, mean in zip(a["max_lambda_max"], a["mean_lambda_max"]))


def test_cli_experiment_writes_metrics(tmp_path, capsys):
    assert (
        main(
            [
                "experiment",
                "--objects",
                "2",
                "--steps",
                "20",
                "--time-limit",
                "1",
                "--out",
                str(tmp_path),
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["objects"] == 2
    for key in METRIC_NAMES:
        assert len(data[key]) == 20 and all(np.isfinite(data[key]))
    # the first a-priori covariance is P0 = I plus one step of process noise
    assert data["max_lambda_max"][0] > 1.0 and min(data["max_lambda_max"]) > 0
    assert "wrote" in capsys.readouterr().out


def test_cli_sweep_keys_metrics_by_object_count(tmp_path):
    assert (
        main(
            [
                "experiment",
                "--objects",
                "1",
                "3",
                "--steps",
                "16",
                "--time-limit",
                "1",
                "--out",
                str(tmp_path),
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["objects"] == [1, 3]
    assert set(data["max_error"]) == {"1", "3"}
    assert len(data["max_error"]["3"]) == 16


def test_cli_reports_bad_options_as_errors(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "--objects", "0", "--steps", "5", "--out", str(tmp_path), "--quiet"])
    assert exc.value.code == 2


def test_model_options_reach_every_cycle_and_its_export():
    """The model options (the paper's model as written, the improved mode's margins) reach the
    cycle's model, and the exported problem rebuilds the same model."""
    sc = Scenario(run={"steps": 20}, solver={"time_limit": 0.5})
    dt = sc.run.dt
    world = PaperWorld(sc, 4, seed=1)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (4, 1, 1)), dt)
    ctrl = cc.RecedingHorizon(
        world.rig, bank, dt, sc.run.horizon, sc.run.execute, time_limit=0.5, mode="improved", tighten=False
    )
    plan = ctrl.replan()
    state, pos, weights, options = ctrl.last_problem
    assert options["tighten"] is False and options["look_margin"].shape == (2,) + weights.shape + (2,)
    model = cc.build_milp(world.rig, state, pos, weights, dt, **options)
    tight = cc.build_milp(world.rig, state, pos, weights, dt, **{**options, "tighten": True})
    assert (model.col_upper[model.layout.b_all] > 0).sum() > (tight.col_upper[tight.layout.b_all] > 0).sum()
    assert_plan_valid(plan, world.rig, state, pos, dt)


def test_future_positions_are_what_the_closed_loop_then_produces_respawns_included():
    # slow launches under strong gravity: objects land (and respawn) inside the 40 steps
    sc = Scenario(objects={"spawn_vy_min": 1.0, "spawn_vy_max": 3.0, "gravity": 9.8})
    world = PaperWorld(sc, 7, seed=4)
    future = world.future_positions(40)
    np.testing.assert_array_equal(future[:, 0], world.positions)  # the world itself did not move
    respawns = 0
    for k in range(1, 40):
        respawns += world.step().sum()
        world.observe(np.zeros((world.rig.m, 2)))
        np.testing.assert_array_equal(future[:, k], world.positions)
    assert respawns > 0
    with pytest.raises(ValueError, match="steps"):
        world.future_positions(0)


def test_clairvoyant_controller_plans_on_the_truth_without_search_or_sigma_margins():
    from camcoord_rs.policy import CLAIRVOYANT_MARGIN

    sc = Scenario(run={"steps": 30})
    dt = sc.run.dt
    world = PaperWorld(sc, 5, seed=2)
    p0 = np.tile(100.0 * np.eye(9), (5, 1, 1))  # very uncertain filters: the normal planner would search
    bank = cc.KalmanBank(world.states + 5.0, p0, dt)
    pol = ImprovedPolicy(margin_sigmas=3.0, max_searched=4, tour_boost=1.0)
    ctrl = cc.RecedingHorizon(
        world.rig, bank, dt, mode="improved", realtime=True, policy=pol, truth=world.future_positions
    )
    ctrl.replan()
    _, planned_on, clairvoyant_weights, options = ctrl.last_problem
    np.testing.assert_array_equal(planned_on, world.future_positions(sc.run.horizon))
    assert ctrl.last_targets.searched.size == 0 and ctrl.last_targets.swept.size == 0
    half = 0.5 * world.rig.fov[:, None, None, :]
    np.testing.assert_allclose(
        options["look_margin"], CLAIRVOYANT_MARGIN * np.broadcast_to(half, options["look_margin"].shape)
    )
    # the weighting is kept: the filters' uncertainty at the true positions
    pos, _, lam = bank.forecast(sc.run.horizon, return_lambda_max=True)
    from camcoord_rs.policy import object_weights

    np.testing.assert_array_equal(clairvoyant_weights, object_weights(world.rig, planned_on, lam, ctrl.execute, pol))
    # the same controller without the truth searches and widens its margins
    plain = cc.RecedingHorizon(
        world.rig, cc.KalmanBank(world.states + 5.0, p0, dt), dt, mode="improved", realtime=True, policy=pol
    )
    plain.replan()
    assert plain.last_targets.searched.size > 0


def test_clairvoyant_controller_rejects_a_bad_truth():
    sc = Scenario()
    dt = sc.run.dt
    world = PaperWorld(sc, 3, seed=0)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (3, 1, 1)), dt)
    with pytest.raises(ValueError, match="truth: must be callable"):
        cc.RecedingHorizon(world.rig, bank, dt, truth=np.zeros((3, 30, 3)))
    ctrl = cc.RecedingHorizon(world.rig, bank, dt, truth=lambda q: np.zeros((3, q - 1, 3)))
    with pytest.raises(ValueError, match=r"truth\(steps\)"):
        ctrl.replan()


def test_clairvoyant_looks_all_hit():
    # On the true positions with a margin inside the view, every executed planned look sees its object.
    sc = Scenario()
    dt = sc.run.dt
    world = PaperWorld(sc, 6, seed=5)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (6, 1, 1)), dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, dt, mode="improved", time_limit=0.5, truth=world.future_positions)
    planned = hits = 0
    assert ctrl.planned_looks().shape == (6,) and not ctrl.planned_looks().any()  # nothing commanded yet
    assert np.isnan(ctrl.forecast_lambda()).all()
    for _ in range(90):
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        visible, seen, z = world.observe(command.angles)
        looks = ctrl.current_plan.looks[:, :, ctrl._k]  # (m, targets): planned for this step
        planned += looks.sum()
        hits += (looks & visible[:, ctrl.last_targets.objects]).sum()
        # the public per-object view of the same looks: each object planned is one seen
        assert not (ctrl.planned_looks() & ~seen).any()
        # no search or sweep points on the truth: every look is at an object's mean
        np.testing.assert_array_equal(ctrl.planned_looks(means_only=True), ctrl.planned_looks())
        assert ctrl.planned_looks().sum() == len(set(ctrl.last_targets.objects[looks.any(axis=0)]))
        ctrl.update(seen, z)
    assert planned >= 10
    assert hits == planned
