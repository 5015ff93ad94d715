"""Session 28 (exploratory): search targets placed where one view holds most of a lost object's
belief. A patch for ``paired.py`` on top of the defaults: a searched object with a particle cloud
is searched, instead of on the seven k-means clusters of its cloud (each paying its cluster's
weight, wherever in the cluster a look grazes it), on seven boxes chosen greedily at the middle
executed step: each the box of ``CS_BOX`` of the half view (1: a whole view) around one particle's
direction from one camera that holds the most weight not yet held by an earlier box (candidates:
the ``CS_CANDIDATES`` heaviest particles). Each box's target is the weighted mean state of the
particles in it, moved by the motion model; it pays the weight its box holds and keeps ``CS_FRAC``
of the half view inside the view's edge, so that a look at it points near the box's middle (with
``CS_BOX`` ≤ ``CS_FRAC`` the view then holds the whole box, at the step it was chosen for and from
its camera). With ``CS_STEPWISE=1`` the views are chosen afresh at every step of the horizon (the
b-th target at step k is step k's b-th view, paying what it holds then). (docs/tracking-history.md, "How much of the belief a search look holds".)

    CS_BOX=1 CS_FRAC=0.5 python paired.py run cs1 20 0-47 --patch cover_search.py
"""

import os

import numpy as np

import camcoord_rs.horizon as H
import camcoord_rs.policy as P
from camcoord_rs.geometry import local_angles_and_mask, wrap_angle
from camcoord_rs.tracking import POSITION

FRAC = float(os.environ.get("CS_FRAC", "0.5"))
BOX = float(os.environ.get("CS_BOX", "1.0"))
STEPWISE = os.environ.get("CS_STEPWISE", "0") == "1"
CANDIDATES = int(os.environ.get("CS_CANDIDATES", "200"))


def searched_rows(n, slot, j):
    """The rows of a cycle's targets (n objects, then :data:`~camcoord_rs.policy.SEARCH_POINTS` per
    searched object) that search object ``j``, the ``slot``-th searched one: its mean's row and
    its cluster targets'."""
    return np.concatenate([[j], n + P.SEARCH_POINTS * slot + np.arange(P.SEARCH_POINTS)])


def searched_inputs_patch(rewrite):
    """A stand-in for ``horizon.cycle_inputs`` that hands the improved mode's inputs, when a cycle
    searches some object and there are particle beliefs, to ``rewrite(out, rig, beliefs,
    execute)`` (``out``: what the plain one returned), and returns what that returns; every other
    cycle's inputs are the plain ones. For the patches that search lost objects on other targets."""
    plain = H.cycle_inputs

    def cycle_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None,
                     beliefs=None):
        out = plain(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved, beliefs)
        if mode != "improved" or beliefs is None or out["targets"].searched.size == 0:
            return out
        return rewrite(out, rig, beliefs, execute)

    return cycle_inputs


def views_holding(rig, at, pick, box, backend="rust"):
    """(particles, m · candidates) bool: which particles (positions ``at`` (particles, 3)) each
    camera's view box of ``box`` of the half view holds when centred on the direction of each
    particle in ``pick`` (camera by camera)."""
    ang, ok = local_angles_and_mask(rig, at[:, None, :], backend=backend)  # (m, particles, 1, 2)
    ang, ok = ang[:, :, 0], ok[:, :, 0]
    inside = []
    for i in range(rig.m):
        half = box * 0.5 * rig.fov[i]
        d0 = np.abs(ang[i, :, None, 0] - ang[i, pick, 0][None, :]) <= half[0]
        d1 = np.abs(wrap_angle(ang[i, :, None, 1] - ang[i, pick, 1][None, :])) <= half[1]
        inside.append(d0 & d1 & ok[i, :, None])
    return np.concatenate(inside, axis=1)


def greedy_views(rig, at, w, pick, boxes):
    """(boxes, particles) the weight of each particle (positions ``at`` (particles, 3), weights
    ``w``) that each of ``boxes`` greedy views holds (candidates: the particles ``pick``)."""
    inside = views_holding(rig, at, pick, BOX).astype(np.float64)
    left = w.copy()
    members = np.zeros((boxes, w.size))
    for b in range(boxes):
        c = int(np.argmax(left @ inside))
        members[b] = left * inside[:, c]
        left = left * (1.0 - inside[:, c])
    return members


def cover_boxes(rig, beliefs, j, p, ref, boxes):
    """(boxes, p, 3) targets and (boxes, p) the weight each holds at each step, for object ``j``'s
    cloud (the same at every step unless ``CS_STEPWISE``)."""
    x, w = beliefs.states[j], beliefs.weights[j]
    powers = beliefs._position_powers(p)  # (p, 3, 9)
    pick = np.argsort(-w, kind="stable")[:CANDIDATES]
    if STEPWISE:  # the views chosen afresh at every step: box b at step k is that step's b-th view
        out, held = np.zeros((boxes, p, 3)), np.zeros((boxes, p))
        for k in range(p):
            at = x @ powers[k].T
            members = greedy_views(rig, at, w, pick, boxes)
            held[:, k] = members.sum(axis=1)
            # a view that holds nothing (the cloud is spent) keeps the heaviest particle, paying nothing
            out[:, k] = np.where(held[:, k, None] > 0, members @ at / np.maximum(held[:, k, None], 1e-300), at[pick[0]])
        return out, held
    members = greedy_views(rig, x @ powers[ref].T, w, pick, boxes)
    held = members.sum(axis=1)
    states = np.zeros((boxes, 9))
    for b in range(boxes):  # a view that holds nothing (the cloud is spent) repeats the one before, paying nothing
        states[b] = members[b] @ x / held[b] if held[b] > 0 else (states[b - 1] if b else x[pick[0]])
    return np.einsum("kab,cb->cka", powers, states), np.broadcast_to(held[:, None], (boxes, p))


def search_on_views(out, rig, beliefs, execute):
    """``out`` (a cycle's inputs) with each searched object's targets on greedy views of its cloud."""
    targets = out["targets"]
    n, p = beliefs.n, targets.positions.shape[1]
    ref = P._middle_executed_step(execute, p)
    pos, margin, shares = targets.positions.copy(), np.array(out["look_margin"], dtype=np.float64), targets.share.copy()
    weights = np.array(out["weights"], dtype=np.float64)
    for slot, j in enumerate(targets.searched):
        if not beliefs.active[j]:
            continue
        rows = searched_rows(n, slot, j)
        boxes, held = cover_boxes(rig, beliefs, int(j), p, ref, rows.size)
        # the weights cycle_inputs gave these rows are the object's weight times each cluster's
        # share (boost included): the same object's weight times the weight each box holds
        share = targets.share[rows]
        object_weight = weights[rows] / np.maximum(share, 1e-300)[:, None]
        pos[rows] = boxes
        weights[rows] = np.maximum(object_weight * held, 1e-12)
        margin[:, rows] = FRAC * 0.5 * rig.fov[:, None, None, :]
        shares[rows] = held[:, ref]
    out["objects"] = pos
    out["weights"] = weights
    out["look_margin"] = margin
    out["targets"] = P.SearchTargets(pos, targets.objects, shares, targets.searched, targets.swept)
    return out


if __name__ == "patch":  # run by paired.py --patch; search_cover.py and particle_targets.py import helpers only
    H.cycle_inputs = searched_inputs_patch(search_on_views)
