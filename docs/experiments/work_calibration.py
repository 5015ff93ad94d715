"""Session 20: how much work a real-time cycle does, to choose ``solver.work_limit``
(docs/tracking-history.md, "A loop bounded by work").

    python work_calibration.py N SEED [STEPS] [section.key=value ...]

e.g. ``python work_calibration.py 20 0 400`` (alone on the machine: it measures the clock); the
overrides change the scenario (session 31: ``cameras.positions=[[-30,0],[30,0]]``). One
real-time run of the improved mode (no work limit): where each cycle's plan came from (look
search, shifted previous plan, greedy, solver), the cycles' statuses, and the look-search rounds a
cycle ran over all its searches (median, 5th and 95th percentile). Then the wall time of 50 and
100 rounds a search (two searches, no deadline) on ``bench.make_inputs(2, N, 30)``.

With ``OLD_CORE`` set to another build's ``camcoord_rs/_core*.so`` (as for ``old_core.py``), the
planner's calls go to that build: both builds measured from one checkout (session 41).
"""

import collections
import os
import sys
import time
from dataclasses import replace

import numpy as np

from camcoord_rs import bench, solve
from camcoord_rs.experiment import simulate
from camcoord_rs.milp import DEFAULT_FOV_MARGIN
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path

n, seed = int(sys.argv[1]), int(sys.argv[2])
rest = sys.argv[3:]
steps = int(rest.pop(0)) if rest and "=" not in rest[0] else 400
scenario = apply_overrides(load_scenario(paper_scenario_path()), rest)
rounds = []
if os.environ.get("OLD_CORE"):
    from old_core import load_core

    solve._core = load_core(os.environ["OLD_CORE"])
_plain_core = solve._core


class _CountingCore:
    """``_core`` with ``reach_plan`` recording the rounds it ran."""

    def __getattr__(self, name):
        return getattr(_plain_core, name)

    def reach_plan(self, *args):
        out = _plain_core.reach_plan(*args)
        if out is not None:
            rounds.append(out[2])
        return out


solve._core = _CountingCore()
run = simulate(replace(scenario, realtime=True, mode="improved", steps=steps), n, seed)
solve._core = _plain_core
print(f"{n} objects, seed {seed}, {steps} steps, {len(run.cycles)} cycles")
print("  plans from:", dict(collections.Counter(c.source for c in run.cycles)))
print("  statuses:", dict(collections.Counter(c.status for c in run.cycles).most_common(4)))
print(f"  look-search rounds a cycle: median {np.median(rounds):.0f}, 5th-95th percentile "
      f"{np.percentile(rounds, 5):.0f}-{np.percentile(rounds, 95):.0f}")
inp = bench.make_inputs(2, n, 30, 1)
model = solve.build_milp(inp.rig, inp.state, inp.positions, inp.weights, bench.DT)
for limit in (50, 100):
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        solve.reach_accels(model, inp.rig, inp.state, inp.weights, bench.DT, DEFAULT_FOV_MARGIN, max_seconds=np.inf,
                           max_rounds=limit, threads=solve.WORK_SEARCHES)
        times.append(time.perf_counter() - t0)
    print(f"  {limit} rounds a search (2x{n}x30): {1e3 * np.median(times):.1f} ms")
