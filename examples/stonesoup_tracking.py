"""Stone Soup tracking with camcoord_rs's sensor manager against Stone Soup's own.

Stone Soup ground truth (objects moving at near-constant velocity below two pan/tilt cameras), a
Stone Soup Kalman tracker (Mahalanobis gating, global nearest neighbour association, two-point
initiation, covariance-based deletion) fed by the cameras' detections, and OSPA from Stone
Soup's metric. The same truths are tracked twice: the cameras driven by
`camcoord_rs.stonesoup.CamcoordSensorManager` (every camera planned jointly, 30 steps ahead),
and by Stone Soup's `BruteForceSensorManager` with its `UncertaintyRewardFunction` over the
cameras' pointing actions (docs/stonesoup.md).

Run: python examples/stonesoup_tracking.py [--steps 200] [--objects 8] [--out stonesoup.png]
"""

from __future__ import annotations

import argparse
import datetime
import time

import numpy as np
from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
from stonesoup.deleter.error import CovarianceBasedDeleter
from stonesoup.hypothesiser.distance import DistanceHypothesiser
from stonesoup.initiator.simple import MultiMeasurementInitiator
from stonesoup.measures import Mahalanobis
from stonesoup.metricgenerator.ospametric import OSPAMetric
from stonesoup.models.transition.linear import CombinedLinearGaussianTransitionModel, ConstantVelocity
from stonesoup.predictor.kalman import KalmanPredictor
from stonesoup.sensormanager import BruteForceSensorManager
from stonesoup.sensormanager.reward import UncertaintyRewardFunction
from stonesoup.types.array import CovarianceMatrix, StateVector
from stonesoup.types.groundtruth import GroundTruthPath, GroundTruthState
from stonesoup.types.state import GaussianState
from stonesoup.types.track import Track
from stonesoup.updater.kalman import KalmanUpdater

from camcoord_rs.stonesoup import CamcoordSensorManager, PanTiltCamera

DT = 0.1  # s, a step of the truths, the tracker and the plans
DECIDE = 2  # steps between two decisions of a manager
START = datetime.datetime(2026, 1, 1)


def truths(n: int, steps: int, seed: int = 1) -> list[GroundTruthPath]:
    rng = np.random.default_rng(seed)
    np.random.seed(seed)  # noqa: NPY002 - Stone Soup's transition noise draws from the global generator
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.05)] * 3)
    paths = []
    for _ in range(n):
        (px, py), (vx, vy) = rng.normal(0.0, 12.0, 2), rng.normal(0.0, 1.5, 2)
        x = StateVector([px, vx, py, vy, 50.0, 0.0])  # Stone Soup's (x, ẋ, y, ẏ, z, ż), z up
        path = GroundTruthPath([GroundTruthState(x, timestamp=START)])
        for k in range(1, steps + 1):
            path.append(
                GroundTruthState(
                    transition.function(path[-1], noise=True, time_interval=datetime.timedelta(seconds=DT)),
                    timestamp=START + datetime.timedelta(seconds=k * DT),
                )
            )
        paths.append(path)
    return paths


def cameras(rate: float) -> list[PanTiltCamera]:
    limits = np.tile([-rate, rate], (2, 1))
    return [
        PanTiltCamera(position=StateVector([x, 0.0, 100.0]), rate_limits=limits, resolution=0.4, seed=s)
        for s, x in ((1, -20.0), (2, 20.0))
    ]


def run(manager_name: str, paths, steps: int) -> dict:
    cams = cameras(rate=2.0)
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.05)] * 3)
    predictor = KalmanPredictor(transition)
    updater = KalmanUpdater(cams[0].measurement_model)
    hypothesiser = DistanceHypothesiser(predictor, updater, measure=Mahalanobis(), missed_distance=5)
    associator = GNNWith2DAssignment(hypothesiser)
    deleter = CovarianceBasedDeleter(covar_trace_thresh=400.0)
    initiator = MultiMeasurementInitiator(
        prior_state=GaussianState(StateVector(np.zeros(6)), CovarianceMatrix(np.diag([4.0, 4.0, 4.0, 4.0, 4.0, 4.0]))),
        deleter=deleter,
        data_associator=associator,
        updater=updater,
        min_points=2,
    )
    # the tracker starts cued: one track per object at its true start, as after a detection sweep
    tracks = {Track([GaussianState(p[0].state_vector, CovarianceMatrix(np.eye(6)), timestamp=START)]) for p in paths}
    if manager_name == "camcoord_rs":
        manager = CamcoordSensorManager(sensors=set(cams), dt=DT, horizon=30, time_limit=0.1)
    else:
        manager = BruteForceSensorManager(
            sensors=set(cams), reward_function=UncertaintyRewardFunction(predictor, updater)
        )
    ospa, alive, followed, decide_s = [], [], [], []
    metric = OSPAMetric(c=10, p=1)
    for k in range(1, steps + 1):
        now = START + datetime.timedelta(seconds=k * DT)
        if (k - 1) % DECIDE == 0:
            until = now + datetime.timedelta(seconds=(DECIDE - 1) * DT)
            t0 = time.perf_counter()
            config = manager.choose_actions(tracks, until)[0]
            decide_s.append(time.perf_counter() - t0)
            for cam, actions in config.items():
                cam.add_actions(actions)
        truth_now = {p[k] for p in paths}
        detections = set()
        for cam in cams:
            cam.act(now)
            detections |= cam.measure(truth_now)
        hypotheses = associator.associate(tracks, detections, now)
        used = set()
        for t, hyp in hypotheses.items():
            if hyp:
                t.append(updater.update(hyp))
                used.add(hyp.measurement)
            else:
                t.append(hyp.prediction)
        tracks -= deleter.delete_tracks(tracks)
        tracks |= initiator.initiate(detections - used, now)
        states = [t.state for t in tracks]
        ospa.append(metric.compute_OSPA_distance(states, list(truth_now)).value if states else 10.0)
        alive.append(len(tracks))
        # an object is tracked when a track's position estimate lies within 3 units of it
        est = np.array([np.asarray(s.state_vector, dtype=float)[[0, 2, 4], 0] for s in states]).reshape(-1, 3)
        true = np.array([np.asarray(t.state_vector, dtype=float)[[0, 2, 4], 0] for t in truth_now])
        near = np.linalg.norm(true[:, None] - est[None], axis=2).min(axis=1) <= 3.0 if len(est) else np.zeros(len(true))
        followed.append(float(np.mean(near)))
    return {
        "ospa": np.array(ospa),
        "tracks": np.array(alive),
        "followed": np.array(followed),
        "decide": np.array(decide_s),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--objects", type=int, default=8)
    ap.add_argument("--out", default="stonesoup.png")
    args = ap.parse_args()
    paths = truths(args.objects, args.steps)
    results = {name: run(name, paths, args.steps) for name in ("camcoord_rs", "Stone Soup brute force")}
    print(f"{args.objects} objects, {args.steps} steps of {DT} s, a decision every {DECIDE * DT:.1f} s")
    print("| manager | mean OSPA (c = 10) | objects tracked (within 3) | tracks at the end | median decision (s) |")
    print("|---|---:|---:|---:|---:|")
    for name, r in results.items():
        print(
            f"| {name} | {r['ospa'].mean():.2f} | {100 * r['followed'].mean():.1f} % | {r['tracks'][-1]} "
            f"| {np.median(r['decide']):.3f} |"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, r in results.items():
        ax.plot(DT * np.arange(1, args.steps + 1), r["ospa"], label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("OSPA (c = 10, p = 1)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
