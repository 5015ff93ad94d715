"""Commands for real heads: setpoints that reproduce the plan, written as CSV and JSON; the
receding horizon run against a simulated head that lags, planning from the pose it reports."""

import csv
import json

import numpy as np
import pytest
from checks import assert_plan_valid

import camcoord_rs as cc
from camcoord_rs.heads import PanTiltDriver, SimulatedHead, carried_pose, drive, write_setpoints
from camcoord_rs.scenario import Scenario
from camcoord_rs.sim import PaperWorld, step_metrics
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def a_plan(m=2, n=4, p=12):
    rig = paper_rig(m)
    state = cc.CameraState(np.full((m, 2), 0.1), np.full((m, 2), -0.5), np.zeros((m, 2)))
    return rig, cc.plan(rig, state, objects_near(rig, n, p), weights_for(n, p), DT, work_limit=5)


def test_setpoints_reproduce_the_plan_in_radians_and_degrees():
    rig, plan = a_plan()
    points = plan.setpoints(100.0, accelerations=True)
    assert points.dtype.names == (
        "camera",
        "step",
        "time",
        "tilt",
        "pan",
        "tilt_rate",
        "pan_rate",
        "tilt_accel",
        "pan_accel",
    )
    assert len(points) == 2 * 12
    for i in range(2):
        mine = points[points["camera"] == i]
        np.testing.assert_array_equal(mine["step"], np.arange(12))
        np.testing.assert_allclose(mine["time"], 100.0 + DT * np.arange(12))
        np.testing.assert_array_equal(mine["tilt"], plan.angles[i, :, 0])
        np.testing.assert_array_equal(mine["pan"], plan.angles[i, :, 1])
        np.testing.assert_array_equal(mine["pan_rate"], plan.rates[i, :, 1])
        np.testing.assert_array_equal(mine["tilt_accel"], plan.accels[i, :, 0])
    degrees = plan.setpoints(0.0, degrees=True, steps=5)
    assert len(degrees) == 10 and "tilt_accel" not in degrees.dtype.names
    np.testing.assert_allclose(np.radians(degrees["pan"][:5]), plan.angles[0, :5, 1], rtol=1e-15)
    with pytest.raises(ValueError, match="steps: the plan has 12 steps"):
        plan.setpoints(0.0, steps=13)
    with pytest.raises(ValueError, match="t0: must be finite"):
        plan.setpoints(np.nan)


def test_setpoints_are_written_as_csv_and_json_that_read_back(tmp_path):
    _, plan = a_plan()
    points = plan.setpoints(5.0)
    write_setpoints(tmp_path / "s.csv", points)
    write_setpoints(tmp_path / "s.json", points)
    with open(tmp_path / "s.csv") as f:
        rows = list(csv.DictReader(f))
    records = json.loads((tmp_path / "s.json").read_text())
    assert len(rows) == len(records) == len(points)
    for row, rec, want in zip(rows, records, points):
        for name in points.dtype.names:
            assert float(row[name]) == rec[name] == want[name].item()
    with pytest.raises(ValueError, match="path: setpoints are written as .csv or .json"):
        write_setpoints(tmp_path / "s.txt", points)


def test_a_pose_is_carried_through_the_commands_sent_since_it_was_measured():
    rig = paper_rig(2)
    pose = cc.CameraState(np.full((2, 2), 0.2), np.full((2, 2), 1.0), np.zeros((2, 2)))
    accels = np.full((2, 3, 2), -10.0)
    carried = carried_pose(rig, pose, accels, DT)
    angles, rates = cc.integrate(
        cc.CameraState(pose.angles, pose.rates, accels[:, 0]), np.concatenate([accels, accels[:, -1:]], axis=1), DT
    )
    np.testing.assert_array_equal(carried.angles, angles[:, -1])
    np.testing.assert_array_equal(carried.rates, rates[:, -1])
    np.testing.assert_array_equal(carried.accels, accels[:, -1])  # the last commanded
    none = np.zeros((2, 0, 2))
    off = carried_pose(rig, cc.CameraState(np.full((2, 2), 99.0), np.zeros((2, 2)), np.full((2, 2), 50.0)), none, DT)
    rig.check_state(off)  # clipped into the bounds, braking at its bound instead of pushing out
    np.testing.assert_array_equal(off.angles, rig.angle_limits[..., 1])
    assert (off.accels <= 0).all()
    # at its bound at full rate toward it: no valid plan from there
    assert (
        carried_pose(rig, cc.CameraState(np.full((2, 2), 99.0), np.full((2, 2), 99.0), np.zeros((2, 2))), none, DT)
        is None
    )


def run_against_a_head(mode, late, compensated=True):
    """Steps with an object in view of the real (simulated) head, ``late``: one planning cycle
    late (else on time), the loop told of it (``compensated``) or not; every plan checked from
    the state it was made from, every command the head received within the bounds."""
    sc = Scenario(run={"steps": 240}, planner={"mode": mode})
    world = PaperWorld(sc, 6, seed=3)
    bank = cc.KalmanBank(world.states, np.tile(np.eye(9), (6, 1, 1)), sc.run.dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, sc.run.dt, sc.run.horizon, mode=mode, work_limit=20)
    lag = ctrl.execute if late else 0
    head = SimulatedHead(world.rig, sc.run.dt, latency=lag, pose_noise=1e-4, seed=1)
    assert isinstance(head, PanTiltDriver)
    seen_steps, plans = [0], []

    def on_step(command):
        head.step()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(head.state.angles)  # what the real head sees
        ctrl.update(seen, z)
        seen_steps[0] += int(seen.any())
        if not plans or plans[-1][0] is not ctrl.current_plan:
            plans.append((ctrl.current_plan, *ctrl.last_problem[:2]))

    drive(ctrl, head, sc.run.steps, latency=lag if compensated else 0, on_step=on_step)
    for plan, start, objects in plans:
        assert_plan_valid(plan, world.rig, start, objects, sc.run.dt)
    commands = np.concatenate(head.received)
    for i in range(world.rig.m):
        mine = commands[commands["camera"] == i]
        for axis, name in enumerate(("tilt", "pan")):
            for limits, field in ((world.rig.angle_limits, name), (world.rig.rate_limits, name + "_rate")):
                lo, hi = limits[i, axis]
                assert ((mine[field] >= lo - 1e-6) & (mine[field] <= hi + 1e-6)).all(), (i, field)
    metrics = step_metrics(world.positions, bank.positions, bank.position_covs)
    assert all(np.isfinite(v) for v in metrics.values())
    return seen_steps[0]


@pytest.mark.parametrize("mode", ["paper", "improved"])
def test_the_loop_against_a_head_one_cycle_late_stays_valid_and_keeps_tracking(mode):
    prompt, late = run_against_a_head(mode, late=False), run_against_a_head(mode, late=True)
    unaware = run_against_a_head(mode, late=True, compensated=False)
    # told of the lag, the late head sees objects on as many steps as a prompt one; not told,
    # it looks where the objects were a cycle ago
    assert late >= 0.9 * prompt > 0 and unaware < 0.7 * prompt, (prompt, late, unaware)


def test_drive_refuses_what_is_not_a_driver():
    rig = paper_rig(1)
    bank = cc.KalmanBank(np.zeros((1, 9)), np.eye(9)[None], DT)
    ctrl = cc.RecedingHorizon(rig, bank, DT)
    with pytest.raises(ValueError, match="driver: expected a PanTiltDriver"):
        drive(ctrl, object(), 3)
    with pytest.raises(ValueError, match="dt"):
        SimulatedHead(rig, 0.0)
    with pytest.raises(ValueError, match="latency"):
        SimulatedHead(rig, DT, latency=-1)


def test_an_experiment_writes_its_executed_commands_as_setpoints(tmp_path):
    from camcoord_rs.cli import main

    out = tmp_path / "run"
    args = ["experiment", "--objects", "3", "--steps", "40", "--work-limit", "5", "--quiet", "--no-figures"]
    assert main([*args, "--setpoints", "deg", "--out", str(out)]) == 0
    with open(out / "setpoints" / "n3_seed0.csv") as f:
        rows = list(csv.DictReader(f))
    traj = np.load(out / "runs" / "n3_seed0.npz")
    m = traj["camera_angles"].shape[1]
    assert len(rows) == 40 * m
    for row in rows[::7]:
        i, t = int(row["camera"]), int(row["step"])
        assert float(row["time"]) == pytest.approx(t * 0.02)
        assert float(row["pan"]) == np.degrees(traj["camera_angles"][t - 1, i, 1])
        assert float(row["tilt_rate"]) == np.degrees(traj["camera_rates"][t - 1, i, 0])
        assert float(row["pan_accel"]) == np.degrees(traj["camera_accels"][t - 1, i, 1])
