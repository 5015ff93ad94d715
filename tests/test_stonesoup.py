"""The Stone Soup integration against the real stonesoup package: the camera's detections feed
Stone Soup's Kalman updater, the manager plans from Stone Soup tracks (appearing, vanishing,
degenerate, none) and its actions make the cameras follow a valid plan; Stone Soup's own action
generators drive the same camera."""

import datetime

import numpy as np
import pytest
from checks import assert_plan_valid

stonesoup = pytest.importorskip("stonesoup")

from stonesoup.models.transition.linear import (  # noqa: E402
    CombinedLinearGaussianTransitionModel,
    ConstantVelocity,
)
from stonesoup.predictor.kalman import KalmanPredictor  # noqa: E402
from stonesoup.types.array import CovarianceMatrix, StateVector  # noqa: E402
from stonesoup.types.groundtruth import GroundTruthState  # noqa: E402
from stonesoup.types.hypothesis import SingleHypothesis  # noqa: E402
from stonesoup.types.state import GaussianState  # noqa: E402
from stonesoup.types.track import Track  # noqa: E402
from stonesoup.updater.kalman import KalmanUpdater  # noqa: E402

from camcoord_rs.stonesoup import (  # noqa: E402
    CamcoordSensorManager,
    PanTiltCamera,
    camera_rig,
    to_package_frame,
    track_forecast,
)

T0 = datetime.datetime(2026, 1, 1)


def seconds(s):
    return T0 + datetime.timedelta(seconds=s)


def two_cameras():
    return [
        PanTiltCamera(position=StateVector([-20.0, 0.0, 100.0])),
        PanTiltCamera(position=StateVector([20.0, 0.0, 100.0])),
    ]


def track(x, y, var, t=T0):
    return Track(
        [GaussianState(StateVector([x, 1.0, y, 0.0, 50.0, 0.0]), CovarianceMatrix(np.eye(6) * var), timestamp=t)]
    )


def test_the_camera_detects_what_is_in_its_view_and_stone_soup_updates_a_track_with_it():
    cam = PanTiltCamera(position=StateVector([0.0, 0.0, 100.0]), seed=1)
    seen = GroundTruthState(StateVector([5.0, 0.0, 0.0, 0.0, 50.0, 0.0]), timestamp=T0)  # +x, below
    away = GroundTruthState(StateVector([-5.0, 0.0, 0.0, 0.0, 50.0, 0.0]), timestamp=T0)
    assert cam.is_detectable(seen) and not cam.is_detectable(away)
    (detection,) = cam.measure({seen, away})
    assert detection.groundtruth_path is seen
    prior = GaussianState(StateVector([4.0, 0.0, 1.0, 0.0, 49.0, 0.0]), CovarianceMatrix(np.eye(6) * 4.0), timestamp=T0)
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.1)] * 3)
    prediction = KalmanPredictor(transition).predict(prior, timestamp=T0)
    posterior = KalmanUpdater(cam.measurement_model).update(SingleHypothesis(prediction, detection))
    assert np.trace(posterior.covar) < np.trace(prior.covar)
    # the package's frame: Stone Soup's z up is the package's y
    np.testing.assert_array_equal(to_package_frame([1.0, 2.0, 3.0]), [1.0, 3.0, 2.0])


def test_the_manager_plans_from_any_tracks_and_its_actions_follow_a_valid_plan():
    cams = two_cameras()
    manager = CamcoordSensorManager(sensors=set(cams), dt=0.1, horizon=20, work_limit=20)
    order = sorted(cams, key=id)
    tracks = {track(0.0, 5.0, 4.0), track(15.0, -5.0, 1.0), track(-10.0, 0.0, 0.0)}  # the last degenerate
    for t, current in ((0.5, tracks), (1.0, tracks | {track(5.0, 8.0, 9.0, seconds(0.5))}), (1.5, set())):
        state_before = manager._state(order, camera_rig(order), order[0].timestamp or T0)
        config = manager.choose_actions(current, seconds(t))[0]
        planned = manager.last_plan
        assert set(config) == set(cams) and planned.angles.shape == (2, 20, 2)
        if current:
            positions, _ = track_forecast(list(current), (0, 2, 4), (1, 3, 5), 0.1, 20, 1.0)
            assert_plan_valid(planned, camera_rig(order), state_before, positions, 0.1)
        for cam, actions in config.items():
            cam.add_actions(actions)
            cam.act(seconds(t))
            i = order.index(cam)
            np.testing.assert_allclose(np.asarray(cam.pointing).ravel(), planned.angles[i, 5], atol=1e-12)
    with pytest.raises(ValueError, match="sensors: the manager plans PanTiltCamera sensors only"):
        CamcoordSensorManager(sensors=set()).choose_actions(set(), seconds(2.0))
    with pytest.raises(ValueError, match="horizon"):
        CamcoordSensorManager(sensors=set(cams), horizon=1).choose_actions(set(), seconds(2.0))


def test_stone_soups_own_generators_drive_the_camera_within_its_rate_limits():
    cam = PanTiltCamera(position=StateVector([0.0, 0.0, 100.0]), resolution=np.radians(10))
    cam.timestamp = T0
    (generator,) = cam.actions(seconds(0.05))
    actions = list(generator)
    reach = 10.0 * 0.05  # rate limit × duration
    targets = np.array([np.asarray(a.target_value).ravel() for a in actions])
    assert len(actions) > 1 and np.all(np.abs(targets) <= reach + 1e-9)
    assert all(a in generator for a in actions)
    cam.add_actions([actions[0]])
    cam.act(seconds(0.05))
    np.testing.assert_allclose(np.asarray(cam.pointing).ravel(), targets[0], atol=1e-9)


def test_the_example_runs_and_compares_the_two_managers(tmp_path, monkeypatch, capsys):
    import runpy
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "stonesoup_tracking.py"
    monkeypatch.setattr(sys, "argv", [str(script), "--steps", "6", "--objects", "2", "--out", str(tmp_path / "o.png")])
    runpy.run_path(str(script), run_name="__main__")
    out = capsys.readouterr().out
    assert "| camcoord_rs |" in out and "| Stone Soup brute force |" in out
    assert (tmp_path / "o.png").stat().st_size > 0
