"""Session 33: where a real-time cycle's time goes with one look search or several
(docs/tracking-history.md, "Plan stability, three ways; one look search per cycle").

    python search_phase.py SEARCHES N SEED STEPS

e.g. ``python search_phase.py 2 20 1 400`` (alone on the machine): the improved mode in real time
with ``solver.look_searches`` = SEARCHES; per cycle the time the look search was given and took,
and the whole planning call's limit and time. Prints their medians and the worst overruns.
"""

import sys
import time
from dataclasses import replace

import paired  # noqa: F401  (the BLAS kernels the stored rows were made with)

import numpy as np

from camcoord_rs import horizon, solve
from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import load_scenario, paper_scenario_path

searches, n, seed, steps = (int(a) for a in sys.argv[1:5])
searched, planned = [], []
real_reach, real_plan = solve.reach_accels, horizon.plan


def timed_reach(*args, **kwargs):
    t = time.perf_counter()
    out = real_reach(*args, **kwargs)
    searched.append((kwargs["max_seconds"], time.perf_counter() - t))
    return out


def timed_plan(*args, **kwargs):
    t = time.perf_counter()
    out = real_plan(*args, **kwargs)
    planned.append((kwargs["time_limit"], time.perf_counter() - t))
    return out


solve.reach_accels = timed_reach
horizon.plan = timed_plan
s = replace(load_scenario(paper_scenario_path()), realtime=True, mode="improved", steps=steps, look_searches=searches)
simulate(s, n, seed)
r, p = np.array(searched), np.array(planned)
print(f"{searches} search(es), {n} objects, seed {seed}, {len(p)} cycles")
print(f"  look search: given median {np.median(r[:, 0]):.4f} s, took {np.median(r[:, 1]):.4f} s, "
      f"ended before its limit by median {np.median(r[:, 0] - r[:, 1]) * 1e3:.1f} ms, worst overrun "
      f"{(r[:, 1] - r[:, 0]).max() * 1e3:.1f} ms")
print(f"  planning call: limit median {np.median(p[:, 0]):.4f} s, took {np.median(p[:, 1]):.4f} s, after the search "
      f"median {np.median(p[:, 1] - r[:, 1]) * 1e3:.1f} ms, worst overrun {(p[:, 1] - p[:, 0]).max() * 1e3:.1f} ms")
