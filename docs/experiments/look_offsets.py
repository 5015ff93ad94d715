"""Session 11: where the cameras sit relative to the objects their executed looks were planned
for, and whether those looks hit (docs/tracking-history.md, "Looks on the edge").

    python look_offsets.py N SEED STEPS [--set planner.KEY=VALUE ...]

Runs the improved mode's closed loop in real time (N objects, SEED, STEPS steps) and, for every
executed step whose plan pays a look at an object's predicted mean, records the camera's
distance from the planned target and the object's true distance from it (per axis, in half
views, the larger axis), whether it was in view, and the forecast λ_max. Prints per λ_max bucket
the looks, the hit rate and the medians, and what share of the plans were a start's own
trajectory (``warm_start:...``) rather than the solver's.
"""

import sys
from dataclasses import replace

import numpy as np

from camcoord_rs.geometry import local_angles, wrap_angle
from camcoord_rs.horizon import RecedingHorizon
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.world import PaperWorld
from camcoord_rs.tracking import KalmanBank

n, seed, steps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
overrides = [a for a in sys.argv[4:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved")
world = PaperWorld(s, n, seed)
p0 = s.initial_var * np.eye(9)
bank = KalmanBank(world.states, np.tile(p0, (n, 1, 1)), s.dt, s.accel_noise_var, s.meas_var)
ctrl = RecedingHorizon(world.rig, bank, s.dt, s.horizon, s.execute, realtime=True, mode="improved", policy=s.policy,
                       reach=s.reach)
half = 0.5 * world.rig.fov
rows = []
for t in range(1, steps + 1):
    cmd = ctrl.next_command()
    k, plan = ctrl._k, ctrl.current_plan
    _, pos, _, _ = ctrl.last_problem
    lam = ctrl.forecast_lambda()
    looks = plan.looks[:, :n, k]
    respawned = world.step()
    ctrl.predict()
    if respawned.any():
        idx = np.flatnonzero(respawned)
        bank.reset(idx, world.states[idx], np.tile(p0, (idx.size, 1, 1)))
    visible, seen, z = world.observe(cmd.angles)
    if t > 100:
        target = local_angles(world.rig, np.ascontiguousarray(pos[:n, k:k + 1]))[:, :, 0]
        true = local_angles(world.rig, np.ascontiguousarray(world.positions[:, None]))[:, :, 0]
        for i, j in zip(*np.nonzero(looks)):
            if not respawned[j]:
                cam = np.abs(wrap_angle(cmd.angles[i] - target[i, j]) / half[i]).max()
                err = np.abs(wrap_angle(true[i, j] - target[i, j]) / half[i]).max()
                rows.append((lam[j], cam, err, visible[i, j], plan.source.startswith("warm_start")))
    ctrl.update(seen, z)
r = np.array(rows, dtype=float)
lam, cam, err, hit, start = r[:, 0], r[:, 1], r[:, 2], r[:, 3] > 0, r[:, 4] > 0
print(f"{len(r)} looks at means; plans that are a start's own trajectory: {start.mean():.0%}")
for lo, hi in [(0, 1), (1, 10), (10, 100), (100, np.inf)]:
    sel = (lam >= lo) & (lam < hi)
    if sel.any():
        print(f"λ_max [{lo}, {hi}): {sel.sum()} looks, hit {hit[sel].mean():.2f}; camera from target: median "
              f"{np.median(cam[sel]):.2f} half views; object from target: median {np.median(err[sel]):.2f}")
