"""Session 26: how often a cycle searches none, one or two objects, the count that
``planner.search_boost_guard = "alone"`` acts on. A patch for ``paired.py`` that changes nothing
in the run; at exit it prints, on stderr, the share of planning cycles by the number of objects
they search (docs/tracking-history.md, "A guarded search boost"):

    python paired.py run cnt20 20 0 --patch searched_count.py
    python paired.py run cnt40 40 0 --patch searched_count.py
"""

import atexit
import sys
from collections import Counter

import camcoord_rs.horizon as H

_plain_cycle_inputs = H.cycle_inputs
_searched = Counter()


def _cycle_inputs(*args, **kwargs):
    out = _plain_cycle_inputs(*args, **kwargs)
    _searched[int(out["targets"].searched.size)] += 1
    return out


def _report():
    total = sum(_searched.values())
    shares = ", ".join(f"{k}: {100 * v / total:.1f} %" for k, v in sorted(_searched.items()))
    print(f"cycles by objects searched ({total} cycles): {shares}", file=sys.stderr)


H.cycle_inputs = _cycle_inputs
atexit.register(_report)
