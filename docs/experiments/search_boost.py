"""Session 25: lost objects weigh more while they are searched. A patch for ``paired.py``
(docs/tracking-history.md, "Where the gap is (session 25)"):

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

Since this session these are the options ``planner.search_boost``, ``planner.search_share = "top"``
and ``planner.search_boost_max_lambda`` (this patch now calls the function they use, the same
arithmetic as its first version, which made the rows stored; ``--set planner.search_share=top``
reran ``sbn``'s seed 0 to the digit). Since session 26 the package boosts by default
(``search_boost`` 3 in cycles that search one object), and this patch's boost comes on top:
its session-25 rows need ``--set planner.search_boost=1`` now.
"""

import os

import camcoord_rs.horizon as H
from camcoord_rs.policy import searched_weights

BOOST = float(os.environ.get("SB_BOOST", "1"))
NORM = os.environ.get("SB_NORM", "0") == "1"
MAXLAM = float(os.environ.get("SB_MAXLAM", "inf"))
_plain_cycle_inputs = H.cycle_inputs


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    if mode == "improved":
        out["weights"] = searched_weights(out["weights"], out["targets"], lam[:, 0], "top" if NORM else "mass", BOOST,
                                          MAXLAM)
    return out


H.cycle_inputs = _cycle_inputs
