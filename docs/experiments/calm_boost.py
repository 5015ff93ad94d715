"""Session 26 (exploratory): the guarded search boost only while no other object is near loss. A
patch for ``paired.py`` on top of the defaults (``search_boost`` 3, ``search_boost_guard =
"alone"``): in a cycle where some object that is not searched has λ_max now above ``CB_LAM`` (3),
the cycle's inputs are those of ``search_boost = 1`` (docs/tracking.md, "A guarded search boost";
the chase of one lost object still costs a tracked one on a few seeds):

    CB_LAM=3 python paired.py run cb3a 20 0-11 --patch calm_boost.py
"""

import os
from dataclasses import replace

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs.policy import ImprovedPolicy

LAM = float(os.environ.get("CB_LAM", "3"))
_plain_cycle_inputs = H.cycle_inputs


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    pol = policy or ImprovedPolicy()
    if mode != "improved" or pol.search_boost == 1.0:
        return out
    near_loss = lam[:, 0] > LAM
    near_loss[out["targets"].searched] = False
    if near_loss.any():
        out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, replace(pol, search_boost=1.0), backend,
                                  unobserved, beliefs)
    return out


H.cycle_inputs = _cycle_inputs
