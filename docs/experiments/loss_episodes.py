"""Session 16: how the steps with a lost object add up (docs/tracking-history.md, "Searching where the
cameras have not looked").

    python loss_episodes.py N SEEDS [--set planner.KEY=VALUE ...]

e.g. ``python loss_episodes.py 20 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15`` and the same with
``--set planner.search_belief=gaussian``. Runs `camcoord_rs.experiment.simulate` (improved mode,
real time, 1000 steps) per seed and prints, over steps 200–1000: the capacity rows (metric,
steps with every object tracked, object-steps tracked); the loss episodes (an object's λ_max
above 10 from its onset until it is back under) that start in the window: how many, their median
length, the share of their object-steps in episodes of 50 steps or more, the share of onsets with
no planned look at the object in the 60 steps before; the share of the window's steps with some
object lost (every episode that reaches into the window), and what it would be if every episode
ended after 1, 10 or 20 steps; and how often planned looks hit, by the object's λ_max.
"""

import sys
from dataclasses import replace

import numpy as np

from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED

FIRST, LONG, BEFORE, CAPS = 200, 50, 60, (1, 10, 20)
BANDS = [0, 1, 3, 10, 30, 100, np.inf]

n, seeds = int(sys.argv[1]), [int(x) for x in sys.argv[2].split(",")]
overrides = [a for a in sys.argv[3:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)
rows, hits = [], np.zeros((2, len(BANDS) - 1))
for seed in seeds:
    T = simulate(s, n, seed).trajectory
    lam, seen, planned = T["lambda_max"], T["observed"], T["planned"]
    steps = lam.shape[0]
    lost = lam > TRACKED
    episodes = []  # (object, onset, length) of every episode that reaches into the window
    for j in range(n):
        onsets = np.flatnonzero(lost[1:, j] & ~lost[:-1, j]) + 1
        if lost[0, j]:
            onsets = np.insert(onsets, 0, 0)
        for t in onsets:
            end = t + int(np.argmin(np.append(lost[t:, j], False)))
            if end > FIRST:
                episodes.append((j, t, end - t))
    in_window = [e for e in episodes if e[1] >= FIRST]  # the onsets the episode statistics count
    lengths = np.array([e[2] for e in in_window], dtype=float)

    def lost_share(cap=None):
        any_lost = np.zeros(steps, dtype=bool)
        for j, t, length in episodes:
            any_lost[t:t + (length if cap is None else min(length, cap))] = True
        return any_lost[FIRST:].mean()

    window = lam[FIRST:].max(axis=1)
    rows.append(dict(metric=np.percentile(window, 95), steps=(window <= TRACKED).mean(),
                     objsteps=(lam[FIRST:] <= TRACKED).mean(), episodes=len(in_window),
                     median_length=np.median(lengths) if in_window else 0.0,
                     long=lengths[lengths >= LONG].sum() / max(lengths.sum(), 1.0),
                     unplanned=np.mean([not planned[max(t - BEFORE + 1, 0):t, j].any() for j, t, _ in in_window])
                     if in_window else 0.0,
                     lost=lost_share(), **{f"cap{c}": lost_share(c) for c in CAPS}))
    band = np.digitize(lam[FIRST:], BANDS[1:-1])
    for b in range(len(BANDS) - 1):
        look = planned[FIRST:] & (band == b)
        hits[:, b] += look.sum(), (look & seen[FIRST:]).sum()
    r = rows[-1]
    print(f"seed {seed}: metric {r['metric']:.3g}, steps {100 * r['steps']:.1f} %, object-steps "
          f"{100 * r['objsteps']:.2f} %; {r['episodes']} episodes (median {r['median_length']:.0f} steps, "
          f"{100 * r['long']:.0f} % of lost object-steps in episodes >= {LONG}); steps with one lost "
          f"{100 * r['lost']:.1f} %, episodes cut at {'/'.join(map(str, CAPS))} steps: "
          + " / ".join(f"{100 * r[f'cap{c}']:.1f}" for c in CAPS) + " %", flush=True)
mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
print(f"{n} objects, seeds {sys.argv[2]}, overrides {overrides or 'none'}: median metric "
      f"{np.median([r['metric'] for r in rows]):.3g}, tracked {sum(r['metric'] <= TRACKED for r in rows)}/{len(rows)}, "
      f"steps {100 * mean['steps']:.1f} %, object-steps {100 * mean['objsteps']:.2f} %")
print(f"per run: {mean['episodes']:.1f} episodes, median length {mean['median_length']:.1f}, "
      f"{100 * mean['long']:.0f} % of lost object-steps in episodes >= {LONG} steps, "
      f"{100 * mean['unplanned']:.0f} % of onsets without a planned look in the {BEFORE} steps before; "
      f"steps with one lost {100 * mean['lost']:.1f} %, episodes cut at {'/'.join(map(str, CAPS))} steps: "
      + " / ".join(f"{100 * mean[f'cap{c}']:.1f}" for c in CAPS) + " %")
print("planned looks that hit, by λ_max: " + ", ".join(
    f"{lo:g}–{hi:g}: {100 * h / max(k, 1):.0f} % of {int(k)}" for lo, hi, k, h in zip(BANDS[:-1], BANDS[1:], *hits)))
