"""Session 25: lost objects weigh more while they are searched. A patch for ``paired.py``
(docs/tracking.md, "Where the gap is (session 25)"):

    SB_BOOST=3 python paired.py run sb3 20 0-47 --patch search_boost.py
    SB_NORM=1 python paired.py run sbn 20 0-47 --patch search_boost.py

The planner found lost objects at once (``lost_truth.py``) tracks nearly as well as the
clairvoyant one; the real planner splits a searched object's weight among the seven targets of its
search (the clusters of its particle cloud, or its mean and six search points), each paying its
share of the mass, so every one of them weighs less than a tracked object's look, and a lost object
is put off until its cloud has spread. With ``SB_BOOST`` B every target of a searched object weighs B
times more; with ``SB_NORM`` 1 its targets' shares are divided by the largest of them, so the most
likely cluster pays the object's whole weight (the others in proportion; applied before the boost).
With ``SB_MAXLAM`` L (inf) only objects whose λ_max is now at most L are treated so: a cloud young
enough to be found soon, not one that has spread over the sky.

    SB_NORM=1 SB_MAXLAM=100 python paired.py run sbn100 20 0-47 --patch search_boost.py
"""

import os

import numpy as np

import camcoord_rs.horizon as H

BOOST = float(os.environ.get("SB_BOOST", "1"))
NORM = os.environ.get("SB_NORM", "0") == "1"
MAXLAM = float(os.environ.get("SB_MAXLAM", "inf"))
_plain_cycle_inputs = H.cycle_inputs


def searched_rows(targets):
    """(rows, owner) the targets of searched objects (their means and search points) and whose."""
    rows = np.flatnonzero(np.isin(targets.objects, targets.searched))
    return rows, targets.objects[rows]


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    if mode != "improved" or out["targets"].searched.size == 0:
        return out
    rows, owner = searched_rows(out["targets"])
    young = lam[owner, 0] <= MAXLAM
    rows, owner = rows[young], owner[young]
    if rows.size == 0:
        return out
    w = out["weights"]  # (targets, p): the object's weight times the target's share
    if NORM:
        share = out["targets"].share[rows]
        top = np.zeros(int(owner.max()) + 1)
        np.maximum.at(top, owner, share)
        w[rows] /= np.maximum(top[owner], 1e-12)[:, None]
    w[rows] *= BOOST
    return out


H.cycle_inputs = _cycle_inputs
