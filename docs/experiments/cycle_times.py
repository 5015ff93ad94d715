"""Session 18: the improved mode's cycle wall times in one real-time run (docs/tracking-history.md, the full
study's cycles).

    python cycle_times.py N SEED [--patch FILE] [--set section.key=value ...]

e.g. ``python cycle_times.py 60 1``: median, 99th percentile and worst wall time of the planning
cycles (budget 0.1 s), how many exceed it, and the five slowest with their status and source. ``--patch FILE`` applies a ``paired.py`` patch
first (session 33: ``one_search.py``); ``--set`` overrides scenario keys (session 39:
``--set planner.tour_boost=1``, the planner without the tour). When the cycles plan a tour
(``planner.tour_boost`` > 1) it also prints what the tour took of them (its forecast, angles and
``tour_arrivals``).
"""

import sys
import time
from dataclasses import replace

import numpy as np
from paired import apply_leading_patch

from camcoord_rs.experiment import simulate
from camcoord_rs.horizon import RecedingHorizon
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path

n, seed = int(sys.argv[1]), int(sys.argv[2])
overrides = [a for a in apply_leading_patch(sys.argv[3:]) if a != "--set"]
cycles, tours = [], []
plain, plain_tour = RecedingHorizon.replan, RecedingHorizon._tour_weights


def replan(self):
    out = plain(self)
    cycles.append(self.cycles[-1])
    return out


def tour_weights(self, *args):
    t0 = time.perf_counter()
    out = plain_tour(self, *args)
    tours.append(time.perf_counter() - t0)
    return out


RecedingHorizon.replan, RecedingHorizon._tour_weights = replan, tour_weights
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)
simulate(s, n, seed)
wall = np.array([c.wall_time for c in cycles])
print(f"{n} objects, seed {seed}: {wall.size} cycles, median {np.median(wall):.4f} s, 99th percentile "
      f"{np.percentile(wall, 99):.4f} s, worst {wall.max():.4f} s, {(wall > 0.1).sum()} over 0.1 s")
for i in np.argsort(-wall)[:5]:
    c = cycles[i]
    print(f"  step {c.step}: {c.wall_time:.4f} s, status {c.status}, source {c.source}")
if tours:
    tours = np.array(tours)
    print(f"the tour: median {1e3 * np.median(tours):.2f} ms, worst {1e3 * tours.max():.2f} ms a cycle")
