"""Session 26 (exploratory): the guarded search boost only while no other object is near loss. A
patch for ``paired.py`` on top of the defaults (``search_boost`` 3, ``search_boost_guard =
"alone"``): in a cycle where some object that is not searched has λ_max now above ``CB_LAM`` (3),
the cycle's inputs are those of ``search_boost = 1`` (docs/tracking-history.md, "A guarded search boost";
the chase of one lost object still costs a tracked one on a few seeds):

    CB_LAM=3 python paired.py run cb3a 20 0-11 --patch calm_boost.py

The rows stored (``cb3a``, ``cb3b``) were made by this patch's first version (commit ea65ea0), which
called ``cycle_inputs`` a second time, with the boost off, in the cycles near loss. That second call
also drew the particle clouds' k-means seeding from their random generator again, so those rows
carry a perturbation of the beliefs' random stream that the real planner does not have, and this
version (one call, the boost applied after it as ``cycle_inputs`` applies it) does not rerun them:
its seed 0 gave metric 323 / 36.7 % of the steps, the stored row 719 / 34.0 %. Session 27 reran
seeds 0–23 with this version (``cb3c`` 0–11 and ``cb3d`` 12–23 side by side on 450cb19:
``paired.py compare ga3 cb3c+cb3d``).
"""

import os
from dataclasses import replace

import camcoord_rs.horizon as H
from camcoord_rs.policy import ImprovedPolicy, searched_weights

LAM = float(os.environ.get("CB_LAM", "3"))
_plain_cycle_inputs = H.cycle_inputs


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    pol = policy or ImprovedPolicy()
    if mode != "improved" or pol.search_boost == 1.0:
        return _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    # the inputs without the boost (the targets do not depend on it), boosted as cycle_inputs
    # boosts them unless an object not searched is near loss: one cycle_inputs call, not two
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, replace(pol, search_boost=1.0), backend,
                              unobserved, beliefs)
    near_loss = lam[:, 0] > LAM
    near_loss[out["targets"].searched] = False
    if not near_loss.any():
        out["weights"] = searched_weights(out["weights"], out["targets"], lam[:, 0], pol.search_share,
                                          pol.search_boost, pol.search_boost_max_lambda, pol.search_boost_guard)
    return out


H.cycle_inputs = _cycle_inputs
