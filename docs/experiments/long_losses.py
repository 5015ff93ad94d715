"""Session 18: where the long loss episodes of one run begin (docs/tracking-history.md, "Where a track dies").

    python long_losses.py N SEED [--set planner.KEY=VALUE ...]

e.g. ``python long_losses.py 20 0``. Runs `camcoord_rs.experiment.simulate` (improved mode, real
time, 1000 steps) and lists every loss episode (λ_max above 10) of 30 steps or more that starts in
steps 200–1000: its start and length, the object's distance to the nearest camera and its
horizontal distance to the nearest camera's vertical axis at the onset, the filter's position
error then, the planned looks at the object during the episode and how it ended; then how many
began within 15 m of an axis and within 50 m of a camera. Real-time runs differ from run to run:
the session's run (90 % of object-steps tracked) had 15 such episodes, 8 and 8.
"""

import sys
from dataclasses import replace

import numpy as np

from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.sim.world import PaperWorld
from visit_gaps import runs_of

FIRST, LONG, AXIS, NEAR = 200, 30, 15.0, 50.0

n, seed = int(sys.argv[1]), int(sys.argv[2])
overrides = [a for a in sys.argv[3:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)
T = simulate(s, n, seed).trajectory
lam, true, est, planned, spawned = (np.asarray(T[k]) for k in ("lambda_max", "true_pos", "est_pos", "planned",
                                                               "respawned"))
cams = PaperWorld(s, n, seed).rig.camera_positions(1)[:, 0]  # (m, 3), the paper's cameras stand still
window = lam[FIRST:].max(axis=1)
print(f"{n} objects, seed {seed}: metric {np.percentile(window, 95):.3g}, object-steps tracked "
      f"{100 * (lam[FIRST:] <= TRACKED).mean():.2f} %")
rows = []
for j in range(n):
    for a, b in zip(*runs_of(lam[:, j] > TRACKED)):
        if a < FIRST or b - a < LONG:
            continue
        dist = np.linalg.norm(true[a, j] - cams, axis=1).min()
        axis = np.hypot(true[a, j, 0] - cams[:, 0], true[a, j, 2] - cams[:, 2]).min()
        end = "run end" if b >= lam.shape[0] else ("landed" if spawned[b - 1:b + 1, j].any() else "found")
        rows.append((dist, axis))
        print(f"  object {j:2d}: steps {a}-{b} ({b - a}), {dist:5.0f} m from a camera, {axis:4.0f} m from an axis, "
              f"error {np.linalg.norm(true[a, j] - est[a, j]):4.1f} m, {planned[a:b, j].sum()} planned looks, {end}")
near = np.array(rows).reshape(-1, 2)
print(f"{len(rows)} episodes of {LONG}+ steps: {(near[:, 1] < AXIS).sum()} began within {AXIS:.0f} m of a camera's "
      f"axis, {(near[:, 0] < NEAR).sum()} within {NEAR:.0f} m of a camera")
