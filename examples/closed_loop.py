"""Run the receding horizon on your own observations: the controller plans, you move the heads,
detect what is in view and feed the detections back.

Here a simple stand-in for the real world (objects drifting at constant velocity, seen when they
are inside a camera's view) takes the heads' and the detector's place.

Run: python examples/closed_loop.py
"""

import numpy as np

import camcoord_rs as cc

DT = 0.02
rig = cc.CameraRig(
    [[-20.0, 100.0, 0.0], [20.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]] * 2, (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0
)

# the truth the stand-in world moves (n, 3) and the tracker's initial estimates of it
rng = np.random.default_rng(1)
n = 8
truth = rng.normal([0.0, 40.0, 0.0], [15.0, 5.0, 15.0], (n, 3))
velocity = rng.normal(0.0, 3.0, (n, 3))
means = np.zeros((n, 9))
means[:, [0, 3, 6]] = truth
means[:, [1, 4, 7]] = velocity
bank = cc.KalmanBank(means, np.tile(np.eye(9), (n, 1, 1)), DT)

ctrl = cc.RecedingHorizon(rig, bank, DT, mode="improved", realtime=True)
seen_steps = np.zeros(n, dtype=int)
for _ in range(150):
    command = ctrl.next_command()  # the cameras' state for this step: send command.angles to the heads
    truth = truth + DT * velocity  # ... the world moves one step ...
    visible = cc.in_view(rig, command.angles[:, None, :], truth[:, None, :])[:, :, 0]  # (m, n)
    seen = visible.any(axis=0)
    measured = truth + rng.normal(0.0, np.sqrt(1e-3), truth.shape)  # ... the detector measures ...
    ctrl.predict()  # a-priori estimates for this step
    ctrl.update(seen, measured)  # correct the filters of the objects in view
    seen_steps += seen

lam = cc.lambda_max(bank.position_covs)
print(f"{len(ctrl.cycles)} planning cycles, {sum(c.wall_time <= 5 * DT for c in ctrl.cycles)} within 0.1 s")
print("steps each object was seen:", seen_steps.tolist())
print("objects tracked now (λ_max ≤ 10):", int((lam <= 10).sum()), "of", n)
