"""Session 27: the look search of this checkout against another build's, on the inputs of real
planning cycles, side by side in one process (docs/tracking-history.md, "A faster look search").

    python reach_speed.py OTHER_CORE [N SEED STEPS ROUNDS]

``OTHER_CORE`` is another build's ``camcoord_rs/_core*.so`` (e.g. unpacked from ``maturin build
--release`` of commit 1b6dfb1). One work-bounded run of the improved mode (N objects, default 20,
seed 0, 600 steps, ``solver.work_limit`` 80) records the look search's inputs of every sixth
cycle; each is then searched by both builds (ROUNDS rounds, default 80, one thread, no deadline,
so both make the same decisions if they are the same search), alternately, three times each.
Prints whether every plan is the same to the bit, and the median over the cycles of each build's
median time and of their ratio. Session 41 added ROUNDS (320: about what a real-time cycle ran in
session 40).
"""

import os
import sys
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")  # as paired.py: the stored rows' kernels

import numpy as np  # noqa: E402

from camcoord_rs import _core, solve  # noqa: E402
from camcoord_rs.experiment import simulate  # noqa: E402
from camcoord_rs.scenario import load_scenario, paper_scenario_path  # noqa: E402
from old_core import load_core  # noqa: E402

other_path = sys.argv[1]
n, seed, steps, rounds = (int(x) for x in (sys.argv[2:6] + ["20", "0", "600", "80"][len(sys.argv[2:6]):]))
other = load_core(other_path)

calls = []


class _RecordingCore:
    """``_core`` with ``reach_plan`` recording its arguments."""

    def __getattr__(self, name):
        return getattr(_core, name)

    def reach_plan(self, *args):
        calls.append(tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args))
        return _core.reach_plan(*args)


solve._core = _RecordingCore()
simulate(replace(load_scenario(paper_scenario_path()), realtime=True, mode="improved", steps=steps, work_limit=80),
         n, seed)
solve._core = _core
ROUNDS, THREADS = 11, 13  # the positions of reach_plan's `max_rounds` and `threads` arguments
same, here, there = True, [], []
for args in calls[::6]:
    args = list(args)
    args[ROUNDS], args[THREADS] = rounds, 1
    times = {_core: [], other: []}
    outs = {}
    for _ in range(3):
        for module in (_core, other):
            t0 = time.perf_counter()
            outs[module] = module.reach_plan(*args)
            times[module].append(time.perf_counter() - t0)
    a, b = outs[_core], outs[other]
    same &= (a is None and b is None) or (a is not None and b is not None and np.array_equal(a[0], b[0])
                                          and a[1] == b[1] and a[2] == b[2])
    here.append(np.median(times[_core]))
    there.append(np.median(times[other]))
here, there = np.array(here), np.array(there)
print(f"{n} objects, seed {seed}: {len(here)} cycles of {len(calls)}, plans the same to the bit: {same}")
print(f"  median time a search ({rounds} rounds, one thread): this checkout {1e3 * np.median(here):.1f} ms, "
      f"the other build {1e3 * np.median(there):.1f} ms; median ratio other/this {np.median(there / here):.2f}")
