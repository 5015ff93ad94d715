"""Session 42: the NumPy twin of the look search in this checkout against the twin of another
commit, on the benchmark's short search (``benches/test_bench_kernels.py``, group
``reach_search-2x20x30``), side by side in one process (docs/performance.md, "Look-set search,
session 42").

    python twin_speed.py REV [REPEATS]

``REV`` is a git revision of this repository (e.g. 31e9b52, before session 42's change); its
``python/camcoord_rs/_numpy/reach.py`` is loaded as a module of its own. Both twins run the
benchmark's search alternately, REPEATS times each (default 5). Prints whether the plans are the
same to the bit, each twin's median time and the median of the ratios.
"""

import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from camcoord_rs import bench
from camcoord_rs._numpy import reach as current

rev = sys.argv[1]
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
source = subprocess.run(["git", "show", f"{rev}:python/camcoord_rs/_numpy/reach.py"], check=True,
                        capture_output=True, text=True, cwd=Path(__file__).parent).stdout
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "reach_other.py"
    # the twin imports its generator relatively; the other commit's file gets this checkout's
    path.write_text(source.replace("from .greedy import", "from camcoord_rs._numpy.greedy import"))
    spec = importlib.util.spec_from_file_location("reach_other", path)
    other = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(other)

search = bench.cases(2, 20, 30)["reach_search"]["numpy"]  # calls current.reach_best at run time
this_twin, other_twin = current.reach_best, other.reach_best
times = {"this": [], "other": []}
plans = {}
try:
    for _ in range(repeats):
        for name, fn in (("this", this_twin), ("other", other_twin)):
            current.reach_best = fn
            started = time.perf_counter()
            plans[name] = search()
            times[name].append(time.perf_counter() - started)
finally:
    current.reach_best = this_twin
same = np.array_equal(plans["this"], plans["other"])
ratio = statistics.median(o / t for o, t in zip(times["other"], times["this"]))
print(f"same plans: {same}; this {statistics.median(times['this']) * 1e3:.0f} ms, {rev} "
      f"{statistics.median(times['other']) * 1e3:.0f} ms, median ratio {ratio:.2f}")
