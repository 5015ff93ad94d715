"""Bad input is a ValueError that names the argument; never a panic, a segfault or a NaN."""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs import _core
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02
GOOD = dict(
    positions=np.zeros((2, 3)),
    mount=np.zeros((2, 2)),
    fov=(0.2, 0.2),
    angle_limits=5.0,
    rate_limits=10.0,
    accel_limits=100.0,
)


def rig_with(**changes):
    return cc.CameraRig(**{**GOOD, **changes})


@pytest.mark.parametrize(
    "changes,needle",
    [
        (dict(positions=np.zeros((2, 2))), "positions"),
        (dict(positions=np.zeros((0, 3))), "positions"),
        (dict(positions=np.array([[0, np.nan, 0], [0, 0, 0]])), "positions"),
        (dict(mount=np.zeros((3, 2))), "mount"),
        (dict(mount=np.array([[0, np.inf], [0, 0]])), "mount"),
        (dict(fov=(0.0, 0.2)), "fov"),
        (dict(fov=(-0.1, 0.2)), "fov"),
        (dict(fov=np.zeros((3, 2)) + 0.1), "fov"),
        (dict(angle_limits=-1.0), "angle_limits"),
        (dict(rate_limits=0.0), "rate_limits"),
        (dict(accel_limits=np.tile([[1.0, -1.0], [-1.0, 1.0]], (2, 1, 1))), "accel_limits"),
        (dict(rate_limits=np.tile([[1.0, 2.0], [-1.0, 1.0]], (2, 1, 1))), "rate_limits"),
        (dict(angle_limits=np.zeros((2, 2))), "angle_limits"),
        (dict(angle_limits="wide"), "angle_limits"),
    ],
)
def test_rig_rejects_bad_arguments(changes, needle):
    with pytest.raises(ValueError, match=needle):
        rig_with(**changes)


def test_state_outside_bounds_is_rejected_by_every_planner_entry():
    rig = rig_with()
    obj = np.ones((1, 3, 3))
    w = np.ones((1, 3))
    bad = cc.CameraState(np.array([[6.0, 0], [0, 0]]), np.zeros((2, 2)), np.zeros((2, 2)))
    for fn in (cc.build_milp, cc.plan):
        with pytest.raises(ValueError, match="state: initial angle of camera 0"):
            fn(rig, bad, obj, w, DT)
    with pytest.raises(ValueError, match="state: has 1 cameras"):
        cc.build_milp(rig, cc.CameraState.zeros(1), obj, w, DT)
    with pytest.raises(ValueError, match="rates"):
        cc.CameraState(np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((2, 2)))


@pytest.mark.parametrize("backend", ["rust", "numpy"])
def test_model_inputs_are_checked(backend):
    rig = paper_rig(2)
    st = cc.CameraState.zeros(2)
    obj = objects_near(rig, 3, 5)
    w = weights_for(3, 5)
    cases = [
        (dict(objects=obj[..., :2]), "objects"),
        (dict(objects=np.where(obj == obj[1, 2, 0], np.nan, obj)), "objects"),
        (dict(weights=w[:, :4]), "weights"),
        (dict(weights=-w), "weights"),
        (dict(weights=np.where(w == w[2, 3], 0.0, w)), "weights"),
        (dict(dt=0.0), "dt"),
        (dict(dt=-1.0), "dt"),
        (dict(dt=np.nan), "dt"),
        (dict(objects=np.zeros((3, 0, 3)), weights=np.zeros((3, 0))), "objects"),
    ]
    for change, needle in cases:
        args = dict(objects=obj, weights=w, dt=DT, **{})
        args.update(change)
        with pytest.raises(ValueError, match=needle):
            cc.build_milp(rig, st, args["objects"], args["weights"], args["dt"], backend=backend)
    with pytest.raises(ValueError, match="camera_positions"):
        cc.build_milp(rig, st, obj, w, DT, backend=backend, camera_positions=np.zeros((2, 4, 3)))
    with pytest.raises(ValueError, match="fov_margin"):
        cc.build_milp(rig, st, obj, w, DT, backend=backend, fov_margin=1.0)
    for lm in (np.zeros((2, 3, 5, 3)), np.zeros((2, 3)), np.full((2, 3, 5, 2), -0.1), np.full((2, 3, 5), np.nan)):
        with pytest.raises(ValueError, match="look_margin"):
            cc.build_milp(rig, st, obj, w, DT, backend=backend, look_margin=lm)
    with pytest.raises(ValueError, match="backend"):
        cc.build_milp(rig, st, obj, w, DT, backend="fortran")


def test_plan_options_are_checked():
    rig = paper_rig(1)
    st = cc.CameraState.zeros(1)
    obj, w = objects_near(rig, 1, 3), weights_for(1, 3)
    with pytest.raises(ValueError, match="time_limit"):
        cc.plan(rig, st, obj, w, DT, time_limit=0)
    with pytest.raises(ValueError, match="mip_rel_gap"):
        cc.plan(rig, st, obj, w, DT, mip_rel_gap=2.0)
    with pytest.raises(ValueError, match="HiGHS rejected option 'no_such_option'"):
        cc.plan(rig, st, obj, w, DT, highs={"no_such_option": 1})
    with pytest.raises(ValueError, match="solver_options: unknown key"):
        cc.plan(rig, st, obj, w, DT, solver_options={"presolve": "off"})
    with pytest.raises(ValueError, match="options: expected a SolverOptions"):
        cc.plan(rig, st, obj, w, DT, {"time_limit": 1.0})


def test_local_angles_inputs_are_checked():
    rig = paper_rig(2)
    with pytest.raises(ValueError, match="objects"):
        cc.local_angles(rig, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="theta0"):
        cc.unwrap_azimuth(np.zeros((2, 1, 3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="angles"):
        cc.unwrap_azimuth(np.zeros((2, 1, 3)), np.zeros(2))


def test_kalman_bank_inputs_are_checked():
    good_m, good_c = np.zeros((2, 9)), np.tile(np.eye(9), (2, 1, 1))
    with pytest.raises(ValueError, match="means"):
        cc.KalmanBank(np.zeros((2, 6)), good_c, DT)
    with pytest.raises(ValueError, match="covs"):
        cc.KalmanBank(good_m, good_c[:1], DT)
    with pytest.raises(ValueError, match="covs"):
        cc.KalmanBank(good_m, good_c + np.triu(np.ones((9, 9)), 1), DT)
    with pytest.raises(ValueError, match="covs"):
        cc.KalmanBank(good_m, np.where(good_c > 0, np.nan, 0.0), DT)
    for name in ("dt", "accel_noise_var", "meas_var"):
        with pytest.raises(ValueError, match=name):
            cc.KalmanBank(good_m, good_c, **{"dt": DT, name: 0.0})
    bank = cc.KalmanBank(good_m, good_c, DT)
    with pytest.raises(ValueError, match="mask"):
        bank.update(np.array([1, 0]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="z"):
        bank.update(np.array([True, False]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="p"):
        bank.forecast(0)
    with pytest.raises(ValueError, match="pos_cov"):
        cc.paper_weights(np.zeros((2, 3, 3)))


def test_extension_functions_raise_value_errors_not_panics():
    with pytest.raises(ValueError, match="objects"):
        _core.local_angles(np.zeros((2, 4, 3)), np.zeros((2, 2)), np.zeros((3, 5, 3)))
    with pytest.raises(ValueError, match="mount"):
        _core.local_angles(np.zeros((2, 4, 3)), np.zeros((3, 2)), np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match="dt"):
        _core.kalman_predict(np.zeros((1, 9)), np.zeros((1, 9, 9)), -1.0, 0.1)
    with pytest.raises(ValueError, match="covs"):
        _core.kalman_forecast(np.zeros((1, 9)), np.zeros((2, 9, 9)), 0.1, 0.1, 3)
    with pytest.raises(ValueError, match="weights"):
        _core.build_milp(
            np.zeros((1, 2, 3)),
            np.zeros((1, 2)),
            np.ones((1, 2)),
            np.zeros((1, 3, 2, 2)),
            np.zeros((1, 3, 2)),
            np.ones((2, 2, 3)),
            np.ones((2, 3)),
            0.1,
            0.0,
        )


def test_requests_too_large_are_refused_at_once_with_their_sizes():
    import time

    from camcoord_rs import _core

    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    huge = np.broadcast_to(np.array([0.0, 40.0, 0.0]), (3_000_000, 30, 3))  # a view: nothing allocated
    t0 = time.perf_counter()
    with pytest.raises(MemoryError, match=r"build_milp: 2 cameras × 3000000 objects × 30 steps needs about [\d.]+ GiB"):
        cc.build_milp(rig, state, huge, np.broadcast_to(1.0, (3_000_000, 30)), DT)
    with pytest.raises(ValueError, match="more than the 2147483647 the model's int32 indices can number"):
        cc.build_milp(rig, state, np.broadcast_to(huge[:1], (10**8, 30, 3)), np.broadcast_to(1.0, (10**8, 30)), DT)
    bank = cc.KalmanBank(np.zeros((230, 9)), np.tile(np.eye(9), (230, 1, 1)), DT)
    with pytest.raises(MemoryError, match="forecast: 230 filters × 10000000 steps needs about"):
        bank.forecast(10_000_000)
    assert time.perf_counter() - t0 < 2.0  # refused before reading the inputs
    # the extension itself refuses what it cannot allocate or index, instead of aborting
    with pytest.raises(MemoryError, match="steps: a forecast of 230 filters"):
        _core.kalman_forecast(bank.means, bank.covs, DT, 0.1, 2**62)
    cams = rig.camera_positions(30)
    with pytest.raises(ValueError, match="int32 indices"):
        _core.build_milp(
            cams,
            rig.mount,
            rig.fov,
            rig.bounds,
            state.stacked(),
            np.broadcast_to(huge[:1], (10**8, 30, 3)),
            np.broadcast_to(1.0, (10**8, 30)),
            DT,
            1e-6,
        )


def test_every_large_allocation_is_checked_against_the_machines_memory(monkeypatch):
    from camcoord_rs import _validate
    from camcoord_rs.milp import DEFAULT_FOV_MARGIN
    from camcoord_rs.starts import reach_accels

    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    obj, w = objects_near(rig, 4, 10), weights_for(4, 10)
    model = cc.build_milp(rig, state, obj, w, DT)
    monkeypatch.setattr(_validate, "physical_memory", lambda: 1 << 10)  # a machine of 1 KiB
    for call, what in [
        (lambda: cc.build_milp(rig, state, obj, w, DT), "build_milp"),
        (lambda: cc.local_angles(rig, obj), "local_angles"),
        (lambda: cc.KalmanBank(np.zeros((4, 9)), np.tile(np.eye(9), (4, 1, 1)), DT).forecast(10), "forecast"),
        (lambda: reach_accels(model, rig, state, w, DT, DEFAULT_FOV_MARGIN), "reach_accels"),
    ]:
        with pytest.raises(MemoryError, match=rf"^{what}: .* needs about .* GiB, more than 50% of this machine's"):
            call()
