"""Session 30 (exploratory): a lost object searched on its particles themselves. A patch for
``paired.py`` on top of the defaults: a searched object with a particle cloud is searched, instead
of on the seven k-means clusters of its cloud (each paying its cluster's whole share whenever a look
has its centre in view, also at the view's edge), on ``PT_K`` particles drawn from the cloud by
systematic resampling (offset ``PT_OFFSET``, no random draw, so the belief's random stream is the
defaults'), each moved by the motion model and paying 1/``PT_K`` of the object's weight, with no
margin. Every target is rewarded at most once per cycle, so a plan earns the object's weight times
the share of its particles some look of the plan holds: the look search and HiGHS then choose the
views, and their drift over the horizon, that hold the most of the belief, which is what session 28
found the cluster targets do not (docs/tracking-history.md, "How much of the belief a search look holds").
The seven rows of the clusters hold the first seven particles; the other ``PT_K`` − 7 are appended
after the sweep points.

    PT_K=24 python paired.py run pt24 20 0-23 --patch particle_targets.py
"""

import os

import numpy as np

import camcoord_rs.horizon as H
import camcoord_rs.policy as P
from cover_search import searched_inputs_patch, searched_rows

K = int(os.environ.get("PT_K", "24"))
OFFSET = float(os.environ.get("PT_OFFSET", "0.5"))


def resampled(weights, k, offset=OFFSET):
    """(k,) indices of ``weights`` (normalised or not) drawn by systematic resampling at
    ``offset`` in [0, 1): each index about k·w times."""
    cum = np.cumsum(weights)
    u = (offset + np.arange(k)) / k * cum[-1]
    return np.minimum(np.searchsorted(cum, u, side="right"), weights.size - 1)


def particle_paths(beliefs, j, p, k):
    """(k, p, 3) positions of ``k`` particles resampled from object ``j``'s cloud, moved over ``p``
    steps by the motion model (step 0 = now)."""
    x = beliefs.states[j][resampled(beliefs.weights[j], k)]
    return np.einsum("kab,cb->cka", beliefs._position_powers(p), x)


def search_on_particles(out, rig, beliefs, execute):
    """``out`` (a cycle's inputs) with each searched object's targets on K of its particles."""
    targets = out["targets"]
    n, p = beliefs.n, targets.positions.shape[1]
    pos, weights = targets.positions.copy(), np.array(out["weights"], dtype=np.float64)
    margin, shares, owners = np.array(out["look_margin"], dtype=np.float64), targets.share.copy(), targets.objects.copy()
    extra_pos, extra_w, extra_owner = [], [], []
    for slot, j in enumerate(targets.searched):
        if not beliefs.active[j]:
            continue
        rows = searched_rows(n, slot, j)
        # the weights cycle_inputs gave these rows are the object's weight (boost included) times
        # each cluster's share: the object's weight is any row's weight over its share
        best = rows[np.argmax(shares[rows])]
        object_weight = weights[best] / max(shares[best], 1e-300)
        per_particle = np.maximum(object_weight / K, 1e-12)
        paths = particle_paths(beliefs, int(j), p, K)
        first = min(K, rows.size)
        pos[rows[:first]] = paths[:first]
        weights[rows] = 1e-12  # rows beyond K (K < 7) pay nothing
        weights[rows[:first]] = per_particle
        shares[rows] = 0.0
        shares[rows[:first]] = 1.0 / K
        margin[:, rows] = 0.0
        if K > rows.size:
            extra_pos.append(paths[first:])
            extra_w.append(np.broadcast_to(per_particle, (K - first, p)))
            extra_owner.append(np.full(K - first, j))
    if extra_pos:
        extra = sum(e.shape[0] for e in extra_pos)
        pos = np.concatenate([pos, *extra_pos], axis=0)
        weights = np.concatenate([weights, *extra_w], axis=0)
        margin = np.concatenate([margin, np.zeros((margin.shape[0], extra) + margin.shape[2:])], axis=1)
        shares = np.concatenate([shares, np.full(extra, 1.0 / K)])
        owners = np.concatenate([owners, *extra_owner])
    out["objects"] = pos
    out["weights"] = weights
    out["look_margin"] = margin
    out["targets"] = P.SearchTargets(pos, owners, shares, targets.searched, targets.swept)
    return out


if __name__ == "patch":  # run by paired.py --patch
    H.cycle_inputs = searched_inputs_patch(search_on_particles)
