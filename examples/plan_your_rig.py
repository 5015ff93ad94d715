"""Plan one cycle for your own rig: two cameras, a few objects from your tracker, a 0.3 s budget.

Run: python examples/plan_your_rig.py
"""

import numpy as np

import camcoord_rs as cc

# two cameras 100 units up, looking straight down, with 15° fields of view
rig = cc.CameraRig(
    positions=[[-20.0, 100.0, 0.0], [20.0, 100.0, 0.0]],  # (m, 3), y up
    mount=[[-np.pi / 2, 0.0]] * 2,  # (m, 2): elevation, azimuth the offsets count from
    fov=(np.pi / 12, np.pi / 12),  # full angles (rad)
    angle_limits=5 * np.pi,
    rate_limits=10.0,
    accel_limits=100.0,  # ±s on both axes, or (m, 2, 2)
)
state = cc.CameraState.zeros(rig.m)  # at rest at the mount orientation

# your tracker's estimates: 6 objects, states (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈) and covariances
rng = np.random.default_rng(0)
means = np.zeros((6, 9))
means[:, [0, 3, 6]] = rng.normal([0.0, 40.0, 0.0], [15.0, 5.0, 15.0], (6, 3))
bank = cc.KalmanBank(means, np.tile(np.eye(9), (6, 1, 1)), dt=0.02)

positions, covariances = bank.forecast(30)  # (n, 30, 3), (n, 30, 3, 3); step 0 = now
weights = cc.paper_weights(covariances)  # (n, 30), eq. (41)
plan = cc.plan(rig, state, positions, weights, 0.02, time_limit=0.3)

print(plan.status, plan.source, f"objective {plan.objective:.1f}")
print("pan/tilt offsets over the next 30 steps:", plan.angles.shape)  # (m, 30, 2), always valid
print("objects some camera sees:", plan.sees.any(axis=(0, 2)))  # plan.sees is (m, n, 30)
