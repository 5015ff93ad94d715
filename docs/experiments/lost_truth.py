"""Session 25: how much of the gap to the clairvoyant planner is the search for lost objects? A
patch for ``paired.py`` (docs/tracking-history.md, "Where the gap is (session 25)"):

    LT_FROM=10 python paired.py run lt10 20 0-47 --patch lost_truth.py
    LT_FROM=3 python paired.py run lt3 20 0-47 --patch lost_truth.py

Every cycle of the improved mode, each object whose λ_max now (the forecast's first step) exceeds
``LT_FROM`` is planned on its true future positions, as the clairvoyant planner plans every object:
no search or sweep points, the margin of a well-known object; its looks weigh what its filter's
λ_max says, as usual. The filters, the beliefs of the others and the world are unchanged; such an
object is measured only when a camera has it in view, so the cameras still have to get there. With
``LT_FROM`` 10 that is a search that finds every lost object at the first look (an upper bound of
any search); with 3, also the looks at objects about to be lost never miss. The rows stored were
made with session 25's defaults: since session 26 add ``--set planner.search_boost=1`` to rerun
them (the other objects' searches are boosted by default now).
"""

import os

import numpy as np

import camcoord_rs.experiment as E
import camcoord_rs.horizon as H
from camcoord_rs.policy import ImprovedPolicy, object_weights

FROM = float(os.environ.get("LT_FROM", "10"))
_world = {}
_plain_cycle_inputs = H.cycle_inputs


class _KnownWorld(E.PaperWorld):
    """The simulation's world, remembered so that the planner can ask it for the truth."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _world["now"] = self


def _cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                  beliefs=None):
    known = np.flatnonzero(lam[:, 0] > FROM)
    if mode != "improved" or known.size == 0:
        return _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    pol = policy or ImprovedPolicy()
    q = positions.shape[1]
    positions, pos_cov, lam_real = positions.copy(), pos_cov.copy(), lam
    positions[known] = _world["now"].future_positions(q)[known]
    pos_cov[known] = 1e-6 * np.eye(3)
    lam = lam.copy()
    lam[known] = 1e-6
    out = _plain_cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
    # the first n targets are the objects' means (not searched, no sweep: weight share 1); give the
    # known ones the weight their filters' uncertainty asks for, as cycle_inputs computes it
    p = out["weights"].shape[1]
    real = object_weights(rig, positions[:, :p], lam_real[:, q - p:], execute, pol, unobserved)
    assert np.array_equal(out["targets"].objects[known], known)
    out["weights"][known] = np.maximum(real[known], 1e-12)
    return out


E.PaperWorld = _KnownWorld
H.cycle_inputs = _cycle_inputs
