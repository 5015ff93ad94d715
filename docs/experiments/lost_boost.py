"""Session 29 (exploratory): objects already lost but not searched weigh more. A patch for
``paired.py`` on top of the defaults:

    LB_BOOST=3 LB_GUARD=alone python paired.py run lb3a 20 0-47 --patch lost_boost.py

Every cycle of the improved mode, every object whose λ_max now exceeds ``LB_FROM`` (10: lost by
the tracking metric) and that the cycle does not search (its angular uncertainty is still below
the search threshold, so it is planned on its predicted mean, whose looks hit 97 %) weighs
``LB_BOOST`` times more, all its targets (the mean and any sweep points). With ``LB_GUARD`` ``alone``
only when it is the one object past ``LB_FROM`` (searched or not), as the search boost is guarded;
``none``: always. Why: at 20 objects about a third of the lost object-steps are of such objects
(``lost_kinds`` in docs/tracking-history.md, session 29), whose weight log(1 + λ/0.1) is barely above that of
an object seen a few dozen steps ago, so the plans keep putting them off; unlike the urgency
weights tried before (sessions 4, 13, 16, 17), this acts only on objects the metric already
counts as lost.
"""

import os

import numpy as np

import camcoord_rs.horizon as H

BOOST = float(os.environ.get("LB_BOOST", "3"))
FROM = float(os.environ.get("LB_FROM", "10"))
GUARD = os.environ.get("LB_GUARD", "alone")
_plain_cycle_inputs = H.cycle_inputs


def boosted_rows(objects, searched, lam_now, start, boost, guard):
    """(targets,) factor on each target's weight: ``boost`` for the targets (``objects`` (targets,),
    the object of each) of every object whose λ_max now (``lam_now`` (n,)) exceeds ``start`` and that
    is not in ``searched``; with ``guard`` ``"alone"`` only when a single object exceeds it."""
    lost = lam_now > start
    factor = np.ones(objects.size)
    if guard == "alone" and lost.sum() != 1:
        return factor
    plain_lost = lost.copy()
    plain_lost[searched] = False
    factor[plain_lost[objects]] = boost
    return factor


def cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                 beliefs=None):
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved=unobserved,
                              beliefs=beliefs)
    if mode == "improved":
        targets = out["targets"]
        factor = boosted_rows(targets.objects, targets.searched, np.asarray(lam)[:, 0], FROM, BOOST, GUARD)
        out["weights"] = out["weights"] * factor[:, None]
    return out


if __name__ == "patch":
    if GUARD not in ("alone", "none"):
        raise SystemExit(f"LB_GUARD: must be alone or none, got {GUARD!r}")
    H.cycle_inputs = cycle_inputs
