"""Session 19: an earlier second look at near objects still well known (docs/tracking-history.md, "An early
second look at near objects loses").

    python near_urgency.py N SEEDS [--lag L] [--set planner.KEY=VALUE ...]

e.g. ``python near_urgency.py 20 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15``. Every object whose
near-object factor f reaches 4 at some step of the plan (within 25 m horizontally of a camera's
axis with the default `near_distance` 50) and whose λ_max is at most 3 now is weighed at step k by
max(λf[k], λf[min(k + L, p − 1)]) instead of λf[k] (L = 15 by default), so the planner looks at it
again while it is still easy to find; everything else as shipped. It then runs ``visit_gaps.py``
(improved mode, real time, 1000 steps) with the remaining arguments and prints its rows.
"""

import runpy
import sys
from pathlib import Path

import numpy as np

from camcoord_rs import policy as P

NEAR, WELL_KNOWN = 4.0, 3.0

args = sys.argv[1:]
lag = 15
if "--lag" in args:
    at = args.index("--lag")
    lag = int(args[at + 1])
    del args[at:at + 2]
_plain_near, _plain_weights = P.near_factor, P.executed_weights
_factor = {}


def near_factor(*a, **k):
    # cycle_inputs multiplies λ by this factor and hands the product to executed_weights next
    _factor["f"] = f = _plain_near(*a, **k)
    return f


def executed_weights(lam, *a, **k):
    f = _factor.pop("f", None)
    if f is not None and f.shape == lam.shape:
        rows = (f.max(axis=1) >= NEAR) & (lam[:, 0] / f[:, 0] <= WELL_KNOWN)
        later = np.minimum(np.arange(lam.shape[1]) + lag, lam.shape[1] - 1)
        lam = lam.copy()
        lam[rows] = np.maximum(lam[rows], lam[rows][:, later])
    return _plain_weights(lam, *a, **k)


P.near_factor, P.executed_weights = near_factor, executed_weights
print(f"near objects (factor >= {NEAR:g}, lambda_max <= {WELL_KNOWN:g}) weighed by lambda_max {lag} steps later too")
sys.argv = [str(Path(__file__).with_name("visit_gaps.py"))] + args
runpy.run_path(sys.argv[0], run_name="__main__")
