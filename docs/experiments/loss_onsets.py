"""Session 11: how objects get lost (docs/tracking-history.md, "Looks on the edge").

    python loss_onsets.py N SEED [--set planner.KEY=VALUE ...]

Runs `camcoord_rs.experiment.simulate` (improved mode, real time, 1000 steps) and lists every
onset of a loss after step 200 (λ_max crossing 10): the steps since the object was last seen
(or spawned, when it has not been seen since), how many steps of the executing plans paid a look
at it in that gap, and its elevation above the nearest camera's horizon.
"""

import sys
from dataclasses import replace

import numpy as np

from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path

n, seed = int(sys.argv[1]), int(sys.argv[2])
overrides = [a for a in sys.argv[3:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)
T = simulate(s, n, seed).trajectory
lam, seen, respawned, planned = T["lambda_max"], T["observed"], T["respawned"], T["planned"]
cams = T["camera_positions"]
onsets = unseen_since_spawn = never_planned = 0
for t in range(200, lam.shape[0]):
    for j in np.flatnonzero((lam[t] > 10) & (lam[t - 1] <= 10)):
        k = t - 1
        while k >= 0 and not seen[k, j] and not respawned[k, j]:
            k -= 1
        fresh = bool(respawned[k, j] and not seen[k, j])
        looks = int(planned[k + 1:t + 1, j].sum())
        d = T["true_pos"][t, j] - cams
        r = np.hypot(d[:, 0], d[:, 2])
        elev = np.degrees(np.arctan2(d[np.argmin(np.linalg.norm(d, axis=1)), 1], r.min()))
        onsets += 1
        unseen_since_spawn += fresh
        never_planned += looks == 0
        print(f"step {t} object {j}: {t - k} steps since {'its spawn' if fresh else 'last seen'}, "
              f"{looks} planned look-steps in between, elevation {elev:.0f}°")
print(f"{onsets} onsets; {unseen_since_spawn} of objects not seen since their spawn; {never_planned} without any "
      f"planned look in the gap")
