"""Injected faults: HiGHS returning an error, an infeasible model, an exception inside a HiGHS
callback, a solve that never returns, an exception or a Ctrl-C inside a planning cycle, and an
experiment interrupted between runs. Every plan stays valid, its status names the cause, the
controller keeps running with its filters as they would be without the fault, and an interrupted
experiment keeps the runs it finished, each file whole."""

import json
import threading
import time

import highspy
import numpy as np
import pytest
from checks import assert_plan_valid, run_checked_loop
from highs_stand_in import HighsStandIn, stand_in_for_highs

import camcoord_rs as cc
import camcoord_rs.experiment as experiment
import camcoord_rs.horizon as horizon
import camcoord_rs.solvers as solvers
from camcoord_rs.cli import main
from camcoord_rs.files import replaced_on_success, write_text
from camcoord_rs.scenario import Scenario
from camcoord_rs.sim import PaperWorld
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def solve_with(stand_in, monkeypatch, n=12, p=16, time_limit=2.0, **settings):
    """One plan of ``n`` objects over ``p`` steps whose HiGHS solve goes through ``stand_in``;
    the plan (checked valid), the stand-ins made and the call's wall time."""
    made = stand_in_for_highs(monkeypatch, stand_in)
    rig = paper_rig(2, seed=1)
    obj, w = objects_near(rig, n, p, seed=4), weights_for(n, p, seed=4)
    state = cc.CameraState.zeros(2)
    t0 = time.perf_counter()
    plan = cc.plan(rig, state, obj, w, DT, time_limit=time_limit, neighbourhood=False, **settings)
    took = time.perf_counter() - t0
    assert_plan_valid(plan, rig, state, obj, DT)
    return plan, made, took


class RunReturnsError(HighsStandIn):
    """HiGHS's run fails at once (what it does on an internal error)."""

    def run(self):
        self.returned.append(time.perf_counter())
        return highspy.HighsStatus.kError


class Infeasible(HighsStandIn):
    """The model handed over is infeasible: a row 0 >= 1."""

    def run(self):
        self.h.addRow(1.0, highspy.kHighsInf, 0, np.zeros(0, dtype=np.int32), np.zeros(0))
        return super().run()


class _RaisingEvent:
    """A callback event whose data cannot be read."""

    def __init__(self, event):
        self._event = event

    @property
    def data_out(self):
        raise RuntimeError("injected fault in a callback")

    def __getattr__(self, name):
        return getattr(self._event, name)


class _RaisingChannel:
    def __init__(self, channel):
        self._channel = channel

    def subscribe(self, callback):
        self._channel.subscribe(lambda event: callback(_RaisingEvent(event)))


class CallbackRaises(HighsStandIn):
    """The plan's improving-solution callback raises inside HiGHS."""

    def __getattr__(self, name):
        attr = getattr(self.h, name)
        return _RaisingChannel(attr) if name == "cbMipImprovingSolution" else attr


def test_highs_returning_an_error_gives_the_best_start_with_the_cause(monkeypatch):
    plan, made, _ = solve_with(RunReturnsError, monkeypatch)
    assert len(made) == 1
    assert plan.status.startswith("fallback:error: HiGHS returned an error (model status")
    assert plan.source.startswith("warm_start:") and plan.objective > 0


def test_an_infeasible_model_gives_the_best_start_with_status_infeasible(monkeypatch):
    plan, made, _ = solve_with(Infeasible, monkeypatch, greedy=False, reach=False)
    assert plan.status == "fallback:infeasible"
    assert plan.source == "fallback"  # no start but braking: greedy and the look search are off


def test_an_exception_in_a_callback_stops_the_solve_and_is_named(monkeypatch):
    """Without the guard HiGHS ends the solve with a bare kSolveError; here the exception is named
    and the solve asked to stop at once instead of running out its 20 s."""
    plan, made, took = solve_with(CallbackRaises, monkeypatch, n=20, p=30, time_limit=20.0, greedy=False, reach=False)
    assert plan.status == "fallback:error: a HiGHS callback raised RuntimeError: injected fault in a callback"
    assert made[0].returned and took < 10.0


def test_a_solve_that_never_returns_is_left_at_its_deadline(monkeypatch):
    """A worker thread whose solve hangs: the plan returns at its budget with the best start, the
    next plans solve on other threads, and the interpreter's exit waits for it only a bounded time."""
    release = threading.Event()

    class Hangs(HighsStandIn):
        def run(self):
            release.wait(120.0)
            return highspy.HighsStatus.kError

    try:
        plan, made, took = solve_with(Hangs, monkeypatch, time_limit=0.3)
        assert plan.status == "fallback:deadline" and took < 3.0
        monkeypatch.undo()  # the next solve is a real one, on another solver thread
        again, _, _ = solve_with(HighsStandIn, monkeypatch, time_limit=1.0)
        assert not again.status.startswith("fallback:error")
        t0 = time.perf_counter()
        solvers._solver_threads.stop_all(timeout=0.5)  # what runs at exit, with the hung thread
        assert time.perf_counter() - t0 < 2.0
    finally:
        release.set()


def closed_loop(steps, fault=None, mode="paper", objects=6, **settings):
    """A closed loop on the paper scenario, bounded by work (so reproducible); ``fault(cycle)``
    is called before each cycle's plan and may raise. Returns the controller, the commands and
    a reference bank fed the same predictions and measurements by hand."""
    sc = Scenario(run={"steps": steps})
    world = PaperWorld(sc, objects, seed=2)
    p0 = np.tile(np.eye(9), (objects, 1, 1))
    bank, reference = cc.KalmanBank(world.states, p0, sc.run.dt), cc.KalmanBank(world.states, p0, sc.run.dt)
    ctrl = cc.RecedingHorizon(
        world.rig, bank, sc.run.dt, sc.run.horizon, mode=mode, work_limit=10, realtime=True, **settings
    )
    real_plan = horizon.plan
    cycle = [0]

    def planning(*args, **kwargs):
        cycle[0] += 1
        if fault is not None:
            fault(cycle[0])
        return real_plan(*args, **kwargs)

    horizon.plan = planning
    commands = []
    try:
        for _ in range(steps):
            while True:
                try:
                    command = ctrl.next_command()
                    break
                except KeyboardInterrupt:  # the caller goes on: the controller replans
                    continue
            commands.append(command)
            world.step()
            ctrl.predict()
            reference.predict()
            _, seen, z = world.observe(command.angles)
            ctrl.update(seen, z)
            reference.update(seen, z)
    finally:
        horizon.plan = real_plan
    return ctrl, commands, reference


def test_a_cycle_whose_planning_raises_brakes_names_the_cause_and_the_loop_goes_on():
    def fault(cycle):
        if cycle in (3, 4):
            raise RuntimeError(f"injected fault in cycle {cycle}")

    ctrl, commands, reference = closed_loop(60, fault)
    statuses = [c.status for c in ctrl.cycles]
    assert statuses[2] == "fallback:error: RuntimeError: injected fault in cycle 3"
    assert statuses[3] == "fallback:error: RuntimeError: injected fault in cycle 4"
    assert [c.source for c in ctrl.cycles[2:4]] == ["fallback", "fallback"]
    assert not any(s.startswith("fallback:error") for s in statuses[:2] + statuses[4:])
    assert isinstance(ctrl.last_fault, RuntimeError) and "cycle 4" in str(ctrl.last_fault)
    # the commands stay valid through the faults (the braking plans executed from where the plans left off)
    rig = ctrl.rig
    angles = np.array([c.angles for c in commands])
    rates = np.array([c.rates for c in commands])
    assert np.all(angles >= rig.angle_limits[..., 0] - 1e-9) and np.all(angles <= rig.angle_limits[..., 1] + 1e-9)
    assert np.all(np.abs(rates) <= rig.rate_limits[..., 1] + 1e-9)
    # the filters hold exactly what the same predictions and measurements give
    np.testing.assert_array_equal(ctrl.bank.means, reference.means)
    np.testing.assert_array_equal(ctrl.bank.covs, reference.covs)


def test_ctrl_c_inside_a_cycle_leaves_the_controller_as_it_was():
    """A KeyboardInterrupt during a cycle's plan propagates; the caller may go on, and the run is
    then the one without the interrupt, command for command and filter for filter."""
    interrupted = []

    def fault(cycle):
        if cycle == 3 and not interrupted:
            interrupted.append(cycle)
            raise KeyboardInterrupt

    ctrl, commands, _ = closed_loop(40, fault)
    plain, plain_commands, _ = closed_loop(40)
    assert interrupted and len(ctrl.cycles) == len(plain.cycles)
    for a, b in zip(commands, plain_commands, strict=True):
        np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_array_equal(ctrl.bank.means, plain.bank.means)
    np.testing.assert_array_equal(ctrl.bank.covs, plain.bank.covs)


def test_every_solve_failing_still_runs_the_loop_with_the_cause_named(monkeypatch):
    stand_in_for_highs(monkeypatch, RunReturnsError)
    sc = Scenario(run={"steps": 45})
    world = PaperWorld(sc, 6, seed=1)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (6, 1, 1)), sc.run.dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, sc.run.dt, sc.run.horizon, time_limit=0.5, neighbourhood=False)
    run_checked_loop(ctrl, world, 45, sc.run.dt)
    assert len(ctrl.cycles) == 3
    assert all(c.status.startswith("fallback:error: HiGHS returned an error") for c in ctrl.cycles), [
        c.status for c in ctrl.cycles
    ]


def small_experiment(tmp_path, objects=(3, 4)):
    sc = Scenario(run={"steps": 12, "objects": list(objects)}, solver={"work_limit": 5})
    path = tmp_path / "scenario.toml"
    path.write_text(sc.to_toml())
    return path


def interrupt_on_call(monkeypatch, call: int):
    """Make the ``call``-th simulation of an experiment raise KeyboardInterrupt (a Ctrl-C)."""
    real = experiment.simulate
    calls = [0]

    def simulate(*args, **kwargs):
        calls[0] += 1
        if calls[0] == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(experiment, "simulate", simulate)


def test_an_interrupted_experiment_keeps_the_runs_it_finished(tmp_path, monkeypatch, capsys):
    scenario = small_experiment(tmp_path)
    out = tmp_path / "out"
    interrupt_on_call(monkeypatch, 2)
    with pytest.raises(SystemExit) as stop:
        main(["experiment", "--scenario", str(scenario), "--out", str(out), "--quiet", "--no-figures"])
    assert stop.value.code == 130
    err = capsys.readouterr().err
    assert "interrupted; 1 of 2 runs finished" in err and str(out) in err
    doc = json.loads((out / "metrics.json").read_text())
    assert [(r["objects"], r["seed"]) for r in doc["runs"]] == [(3, 0)]
    assert (out / "runs" / "n3_seed0.npz").exists() and not (out / "runs" / "n4_seed0.npz").exists()
    assert "| 3 |" in (out / "summary.md").read_text()
    assert not list(out.rglob("*.partial*"))  # every file written whole


def test_an_experiment_interrupted_in_its_second_mode_keeps_the_first(tmp_path, monkeypatch):
    scenario = small_experiment(tmp_path, objects=(3,))
    out = tmp_path / "out"
    interrupt_on_call(monkeypatch, 2)
    with pytest.raises(SystemExit):
        main(
            [
                "experiment",
                "--scenario",
                str(scenario),
                "--modes",
                "paper",
                "improved",
                "--out",
                str(out),
                "--quiet",
                "--no-figures",
            ]
        )
    assert (out / "paper" / "metrics.json").exists() and not (out / "improved" / "metrics.json").exists()
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["mode"] for r in rows] == ["paper"]


def test_a_file_is_written_whole_or_not_at_all(tmp_path):
    path = tmp_path / "metrics.json"
    write_text(path, "old, complete")
    with pytest.raises(KeyboardInterrupt), replaced_on_success(path) as tmp:
        tmp.write_text("half of the n")
        raise KeyboardInterrupt
    assert path.read_text() == "old, complete" and list(tmp_path.iterdir()) == [path]
    with replaced_on_success(path) as tmp:
        tmp.write_text("new, complete")
    assert path.read_text() == "new, complete" and list(tmp_path.iterdir()) == [path]
