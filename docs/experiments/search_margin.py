"""Session 28 (exploratory): margins on a searched object's targets. A patch for ``paired.py`` on
top of the defaults: the targets of every searched object (the seven clusters of its particle
cloud, or its mean and six search points) keep ``SM_FRAC`` of the half view inside the view's edge
instead of none, so that a search look holds the middle of a cluster rather than grazing it
(docs/tracking.md, "How much of the belief a search look covers"):

    SM_FRAC=0.5 python paired.py run sm05 20 0-47 --patch search_margin.py

With ``SM_FRAC`` 0 the patch reruns the defaults to the digit.
"""

import os

import numpy as np

import camcoord_rs.horizon as H

FRAC = float(os.environ.get("SM_FRAC", "0.5"))
_plain_cycle_inputs = H.cycle_inputs


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    targets = out["targets"]
    if mode != "improved" or targets.searched.size == 0 or FRAC == 0:
        return out
    rows = np.isin(targets.objects, targets.searched)
    margin = np.array(out["look_margin"], dtype=np.float64)  # (m, targets, p, 2)
    margin[:, rows] = np.maximum(margin[:, rows], FRAC * 0.5 * rig.fov[:, None, None, :])
    out["look_margin"] = margin
    return out


H.cycle_inputs = _cycle_inputs
