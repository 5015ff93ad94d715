"""Session 12: where objects get lost, by their distance from the nearest camera
(docs/tracking-history.md, "Near objects").

    python near_losses.py N SEEDS [--set planner.KEY=VALUE ...]      # e.g. 20 0,1,2,3

Runs `camcoord_rs.experiment.simulate` (improved mode, real time, 1000 steps) for each seed and
prints, per distance band of steps 200–1000 (true distance to the nearest camera): the object-steps
at which the object was still tracked at the step before (λ_max ≤ 10), the loss onsets among them
(λ_max crossing 10) per 1000 such object-steps, the share of them with a planned look at the
object's predicted mean and how many of those look-steps saw it; then the loss episodes: how many,
how many object-steps they last, and how they ended (seen again, the object landing, the run).
"""

import sys
from dataclasses import replace

import numpy as np

from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED

BANDS = [0, 20, 40, 60, 100, 200, np.inf]
FIRST = 200

n, seeds = int(sys.argv[1]), [int(s) for s in sys.argv[2].split(",")]
overrides = [a for a in sys.argv[3:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)
bands = len(BANDS) - 1
tracked, onsets, planned, hits = (np.zeros(bands) for _ in range(4))
episodes, ends = [], {"seen": 0, "landed": 0, "run": 0}
for seed in seeds:
    T = simulate(s, n, seed).trajectory
    lam, seen, respawned, at_mean = T["lambda_max"], T["observed"], T["respawned"], T["planned_at_mean"]
    dist = np.linalg.norm(T["true_pos"][:, :, None, :] - T["camera_positions"][None, None], axis=-1).min(axis=-1)
    was_tracked = lam[FIRST - 1:-1] <= TRACKED
    lost = lam[FIRST:] > TRACKED
    band = np.digitize(dist[FIRST:], BANDS) - 1
    for b in range(bands):
        here = was_tracked & (band == b)
        tracked[b] += here.sum()
        onsets[b] += (here & lost).sum()
        planned[b] += (here & at_mean[FIRST:]).sum()
        hits[b] += (here & at_mean[FIRST:] & seen[FIRST:]).sum()
    for j in range(n):
        edges = np.diff(np.concatenate([[0], lost[:, j].astype(int), [0]]))
        for start, stop in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            episodes.append(stop - start)
            t = FIRST + stop  # the first step tracked again
            ends["run" if t >= lam.shape[0] else "landed" if respawned[t - 1:t + 1, j].any() else "seen"] += stop - start
    print(f"seed {seed} done", flush=True)
print(f"{n} objects, seeds {seeds}, {' '.join(overrides) or 'defaults'}")
print("| distance (m) | tracked object-steps | onsets per 1000 | planned looks at the mean | of them seen |")
print("|---|---:|---:|---:|---:|")
for b in range(bands):
    print(f"| {BANDS[b]:g}–{BANDS[b + 1]:g} | {tracked[b]:.0f} | {1000 * onsets[b] / max(tracked[b], 1):.2f} | "
          f"{planned[b] / max(tracked[b], 1):.1%} | {hits[b] / max(planned[b], 1):.0%} |")
episodes = np.array(episodes)
print(f"{episodes.size} loss episodes, median {np.median(episodes) if episodes.size else 0:.0f} steps, "
      f"{episodes.sum()} object-steps lost; ended by: " + ", ".join(f"{k} {v}" for k, v in ends.items()))
