"""Observation policies: what each planning cycle asks the MILP to do.

``paper`` is the paper's formulation: weights (41), each object paid once per cycle, looks
allowed up to the edge of the view, 15 of 30 steps executed. ``improved`` changes only what the
planner asks for (docs/method.md §9; its settings are
:class:`~camcoord_rs.options.ImprovedPolicy`):

* log weights that favour the executed steps and near objects (:mod:`camcoord_rs.weights`);
* looks kept a few predicted angular standard deviations inside the view;
* search points for lost objects, on particle beliefs of where they can still be, and sweep
  points for objects near a camera's nadir (:mod:`camcoord_rs.targets`);
* a tour of the cameras across cycles that boosts objects due soon (:mod:`camcoord_rs.tour`);
* replanning every 5 steps instead of 15.

Modes change only the planner; the simulated world is the same in every mode.
"""

from __future__ import annotations

import numpy as np

from .options import ImprovedPolicy
from .rig import CameraRig
from .targets import (
    SEARCH_SPREAD,
    SWEEP_POINTS,
    SWEEP_THRESHOLD,
    SearchTargets,
    belief_search_targets,
    boost_searched,
    search_targets,
    sweep_targets,
)
from .tracking import paper_weights
from .weights import MAX_MARGIN_FRACTION, angular_margin, executed_weights, near_factor

MODES = ("paper", "improved")

#: Steps executed per plan in the paper (its e): the paper mode's, unless a scenario says otherwise.
PAPER_EXECUTE = 15

#: Fraction of the half view the clairvoyant planner keeps its looks inside the edge: solver
#: tolerances (1e-7) would otherwise turn looks planned exactly on the edge into misses.
CLAIRVOYANT_MARGIN = 0.05


def executed_steps(mode: str, policy: ImprovedPolicy | None = None, paper: int = PAPER_EXECUTE) -> int:
    """Steps e executed per plan in ``mode``: ``paper`` in the paper mode (a scenario's
    ``run.execute``), the policy's ``execute`` in the improved one."""
    return (policy or ImprovedPolicy()).execute if mode == "improved" else paper


def object_weights(
    rig: CameraRig, positions: np.ndarray, lam: np.ndarray, execute: int, policy: ImprovedPolicy
) -> np.ndarray:
    """(n, p) what a look at each object at each step weighs in the improved mode, before its
    weight is shared among its targets: :func:`~camcoord_rs.weights.executed_weights` of λ_max,
    near objects weighed up by :func:`~camcoord_rs.weights.near_factor` at their ``positions``
    (n, p, 3)."""
    if policy.near_distance > 0:
        lam = lam * near_factor(rig, positions, policy.near_distance)
    return executed_weights(lam, execute, policy.late_weight, policy.weight_scale, policy.weight_decay)


def cycle_inputs(
    mode: str,
    rig: CameraRig,
    positions,
    pos_cov,
    lam,
    execute: int,
    policy: ImprovedPolicy | None = None,
    backend: str = "rust",
    beliefs=None,
    clairvoyant: bool = False,
) -> dict:
    """What one cycle asks :func:`camcoord_rs.plan` for, in ``mode``.

    Parameters
    ----------
    mode : {"paper", "improved"}
    rig : CameraRig
    positions, pos_cov, lam : (n, p, 3), (n, p, 3, 3), (n, p) arrays
        The forecast: predicted positions (world units), their covariances and λ_max (length²).
    execute : int
        Steps of the plan that will be executed.
    policy : ImprovedPolicy, optional
        The improved mode's settings (default: its defaults).
    backend : {"rust", "numpy"}
    beliefs : LostBeliefs, optional
        Improved mode: searched objects that have a particle cloud are searched on it
        (:func:`~camcoord_rs.targets.belief_search_targets`).
    clairvoyant : bool
        The positions are the truth (the clairvoyant diagnostic): nothing needs searching or
        sweeping, and looks keep :data:`CLAIRVOYANT_MARGIN` of the half view instead of the
        σ-margins.

    Returns
    -------
    dict
        ``objects`` (T, p, 3), the targets: the predicted means, plus search and sweep points in
        the improved mode; ``weights`` (T, p); in the improved mode ``look_margin`` (m, T, p, 2);
        and ``targets``, the :class:`~camcoord_rs.targets.SearchTargets` (not an argument of
        ``plan``).
    """
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
    if mode == "paper":
        return {
            "objects": positions,
            "weights": paper_weights(pos_cov, backend=backend),
            "targets": SearchTargets.plain(positions),
        }
    pol = policy or ImprovedPolicy()
    n = positions.shape[0]
    if clairvoyant:
        targets = SearchTargets.plain(positions)
        margin = angular_margin(rig, positions, lam, 0.0, MAX_MARGIN_FRACTION, min_fraction=CLAIRVOYANT_MARGIN)
    else:
        targets = search_targets(
            rig, positions, pos_cov, lam, execute, SEARCH_SPREAD, pol.search_threshold, pol.max_searched
        )
        if beliefs is not None:
            targets = belief_search_targets(targets, beliefs)
        targets = sweep_targets(rig, targets, lam, execute, pol.sweep_step, SWEEP_POINTS, SWEEP_THRESHOLD)
        margin = angular_margin(rig, positions, lam, pol.margin_sigmas, MAX_MARGIN_FRACTION)
    weights = object_weights(rig, positions, lam, execute, pol)
    # A searched object's points cover its uncertainty: no margin on them or on its mean. Sweep
    # points cover the azimuth of theirs: no margin on them either (the mean keeps its own).
    margin[:, targets.searched] = 0.0
    margin = np.concatenate([margin, np.zeros((rig.m, targets.objects.size - n) + margin.shape[2:])], axis=1)
    weights = np.maximum(weights[targets.objects] * targets.share[:, None], 1e-12)
    if pol.search_boost != 1.0:
        weights = boost_searched(weights, targets, pol.search_boost)
    return {"objects": targets.positions, "weights": weights, "look_margin": margin, "targets": targets}
