"""Where the improved mode looks besides each object's predicted mean: search points for lost
objects and sweep points for objects whose azimuth one look would miss.

An object whose predicted angular uncertainty outgrows the view is lost for a look at its mean.
:func:`search_targets` puts six points at ± :data:`SEARCH_SPREAD` standard deviations along the
principal axes of its position covariance, each paying its share of the object's weight (the
Gaussian mass it stands for), so the plan sweeps the cameras across the region;
:func:`belief_search_targets` moves them onto the clusters of a particle belief that knows where
the cameras looked in vain (:mod:`camcoord_rs.belief`). :func:`sweep_targets` turns an object
near a camera's nadir about that camera's vertical axis. docs/method.md §9.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import finite_array, nonnegative_scalar, positive_int, positive_scalar
from .rig import CameraRig
from .weights import angular_sigma

#: Search points per searched object: ± along each of its position covariance's three axes.
SEARCH_POINTS = 6
#: ... at this many standard deviations from the mean.
SEARCH_SPREAD = 1.5
#: Sweep points on either side of a swept object's mean ...
SWEEP_POINTS = 2
#: ... for objects whose azimuth standard deviation exceeds this fraction of the half view.
SWEEP_THRESHOLD = 0.5


@dataclass(frozen=True)
class SearchTargets:
    """Targets of one cycle: the n objects' predicted means, then six search points for each
    searched (lost) object, then 2S sweep points for each swept object (:func:`sweep_targets`).

    Attributes
    ----------
    positions : (T, p, 3) array, T = n + 6L + 2S·W
        Target positions over the planning steps (world units).
    objects : (T,) int array
        The object each target belongs to (the first n are the objects themselves).
    share : (T,) float array
        Fraction of the object's weight each target pays: 1 for an object neither searched nor
        swept, the Gaussian mass each point stands for (summing to 1 over an object) otherwise.
    searched : (L,) int array
        The searched objects.
    swept : (W,) int array
        The swept objects (none searched).
    """

    positions: np.ndarray
    objects: np.ndarray
    share: np.ndarray
    searched: np.ndarray
    swept: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def not_searched(self, n: int) -> np.ndarray:
        """(n,) bool: the objects this cycle does not search. (A mask rather than np.setdiff1d,
        which imports numpy.ma on its first call: 20 ms of the first real-time cycle.)"""
        n = positive_int("n", n, minimum=0)
        if self.searched.size and self.searched.max() >= n:
            raise ValueError(f"n: the targets search object {self.searched.max()}, so n must exceed it, got {n}")
        mask = np.ones(n, dtype=bool)
        mask[self.searched] = False
        return mask

    @classmethod
    def plain(cls, positions: np.ndarray) -> SearchTargets:
        """The objects themselves and nothing searched."""
        n = positions.shape[0]
        return cls(positions, np.arange(n), np.ones(n), np.zeros(0, dtype=np.int64))


def _middle_executed_step(execute: int, p: int) -> int:
    """The step at which search and sweeps judge an object's uncertainty: the middle executed one."""
    return min(max(execute // 2, 0), p - 1)


def _lost_sigma(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, execute: int, camera_positions=None):
    """(n,) the angular standard deviation (rad) by which :func:`search_targets` judges an object
    lost: √λ_max over its distance to the nearest camera, at the middle executed step."""
    p = positions.shape[1]
    ref = _middle_executed_step(execute, p)
    cams = rig.camera_positions(p, camera_positions)
    dist = np.linalg.norm(positions[None, :, ref, :] - cams[:, None, ref, :], axis=-1).min(axis=0)
    return np.sqrt(np.maximum(lam[:, ref], 0.0)) / np.maximum(dist, 1e-9)


def search_targets(
    rig: CameraRig,
    positions: np.ndarray,
    pos_cov: np.ndarray,
    lam: np.ndarray,
    execute: int,
    spread: float,
    threshold: float,
    max_searched: int,
    camera_positions=None,
) -> SearchTargets:
    """Search points covering the uncertainty regions of the objects a look at the mean would miss.

    An object is searched when √λ_max / distance to the nearest camera, at the middle executed
    step, exceeds ``threshold`` of the smallest half view; the ``max_searched`` most uncertain
    such objects are. Their points sit at ±``spread`` standard deviations along the principal
    axes of the position covariance (axes fixed at the middle executed step, so the points move
    smoothly; extent per step from that step's covariance). ``spread`` 0 or ``max_searched`` 0
    turns the search off.
    """
    spread = nonnegative_scalar("spread", spread, "no search")
    threshold = positive_scalar("threshold", threshold)
    max_searched = positive_int("max_searched", max_searched, minimum=0)
    positions = finite_array("positions", positions, (None, None, 3))
    n, p = positions.shape[:2]
    lam = finite_array("lam", lam, (n, p))
    pos_cov = finite_array("pos_cov", pos_cov, (n, p, 3, 3))
    if n == 0 or spread == 0 or max_searched == 0:
        return SearchTargets.plain(positions)
    ref = _middle_executed_step(execute, p)
    sigma = _lost_sigma(rig, positions, lam, execute, camera_positions)
    lost = np.flatnonzero(sigma > threshold * 0.5 * rig.fov.min())
    searched = lost[np.argsort(-lam[lost, ref], kind="stable")][:max_searched]
    if searched.size == 0:
        return SearchTargets.plain(positions)
    _, axes = np.linalg.eigh(pos_cov[searched, ref])  # (L, 3, 3), eigenvectors in columns
    extent = np.sqrt(np.maximum(np.einsum("lia,lkij,lja->lka", axes, pos_cov[searched], axes), 0.0))  # (L, p, 3)
    offsets = spread * extent[:, :, :, None] * np.transpose(axes, (0, 2, 1))[:, None, :, :]  # (L, p, axis, xyz)
    points = positions[searched][:, :, None, :] + np.concatenate([offsets, -offsets], axis=2)  # (L, p, 6, 3)
    points = np.transpose(points, (0, 2, 1, 3)).reshape(-1, p, 3)
    # The mean and each point stand for the Gaussian mass around them (density ratio e^{-s²/2}).
    q = np.exp(-0.5 * spread * spread)
    share = np.ones(n)
    share[searched] = 1.0 / (1.0 + SEARCH_POINTS * q)
    return SearchTargets(
        positions=np.concatenate([positions, points], axis=0),
        objects=np.concatenate([np.arange(n), np.repeat(searched, SEARCH_POINTS)]),
        share=np.concatenate([share, np.full(SEARCH_POINTS * searched.size, q / (1.0 + SEARCH_POINTS * q))]),
        searched=searched,
    )


def belief_search_targets(targets: SearchTargets, beliefs) -> SearchTargets:
    """``targets`` (from :func:`search_targets`, no sweep points yet) with every searched object
    that has a particle cloud in ``beliefs`` (:class:`~camcoord_rs.belief.LostBeliefs`) searched
    on it: its mean and six search points become the cloud's seven cluster means moved over the
    horizon, each paying its cluster's share of the object's weight."""
    if targets.swept.size:
        raise ValueError("targets: must not have sweep points yet (add them after the belief's search)")
    n, p = beliefs.n, targets.positions.shape[1]
    if targets.positions.shape[0] != n + SEARCH_POINTS * targets.searched.size:
        raise ValueError(
            f"targets: expected {n} objects and {SEARCH_POINTS} points per searched object, got "
            f"{targets.positions.shape[0]} targets"
        )
    if beliefs.clusters != 1 + SEARCH_POINTS:
        raise ValueError(
            f"beliefs: {1 + SEARCH_POINTS} clusters replace the mean and {SEARCH_POINTS} points, got {beliefs.clusters}"
        )
    positions, share = targets.positions.copy(), targets.share.copy()
    for slot, j in enumerate(targets.searched):  # at most max_searched objects
        if not beliefs.active[j]:
            continue
        rows = np.concatenate([[j], n + SEARCH_POINTS * slot + np.arange(SEARCH_POINTS)])
        positions[rows], share[rows] = beliefs.search_positions(int(j), p)
    return SearchTargets(positions, targets.objects, share, targets.searched, targets.swept)


def boost_searched(weights: np.ndarray, targets: SearchTargets, boost: float) -> np.ndarray:
    """``weights`` (targets, p) with the targets of the searched object times ``boost`` when
    ``targets`` searches exactly one object (else unchanged).

    A searched object's weight is split among its seven targets, so each weighs less than a look
    at a tracked object and the plans put the search off while the object's cloud spreads; a lost
    object found at once is what the planner needs most. Boosting every searched object starts
    cascades where the cameras chase two lost objects and lose a third, so only a cycle that
    searches one object boosts it (``docs/tracking.md``, "Levers").
    """
    out = np.array(weights, dtype=np.float64)
    if out.shape[0] != targets.objects.size:
        raise ValueError(f"weights: expected {targets.objects.size} rows (one per target), got {out.shape[0]}")
    if targets.searched.size != 1:
        return out
    rows = np.flatnonzero(np.isin(targets.objects, targets.searched))
    out[rows] *= boost
    return out


def sweep_targets(
    rig: CameraRig,
    targets: SearchTargets,
    lam: np.ndarray,
    execute: int,
    step: float,
    points: int,
    threshold: float,
    camera_positions=None,
) -> SearchTargets:
    """``targets`` plus sweep points for the objects whose azimuth a single look would miss.

    An object that ``targets`` does not search is swept when its azimuth standard deviation
    (:func:`angular_sigma`) from the camera where it is largest, at the middle executed step,
    exceeds ``threshold`` of that camera's azimuth half view. Its ``points`` points on either side
    are its predicted positions turned about that camera's vertical axis (through the camera, at
    every step) by ±s·``step`` rad, s = 1..points: the same elevation and distance from that
    camera, the azimuth shifted. Mean and points share the object's weight in proportion to the
    Gaussian density at their azimuth offset, exp(−(s·step)² / 2σ²).
    """
    step = nonnegative_scalar("step", step, "no sweeps")
    points = positive_int("points", points)
    threshold = positive_scalar("threshold", threshold)
    lam = finite_array("lam", lam, (None, targets.positions.shape[1]))
    n, p = lam.shape
    if n > targets.positions.shape[0]:
        raise ValueError(f"lam: {n} objects, but targets has only {targets.positions.shape[0]} targets")
    if n == 0 or step <= 0:
        return targets
    positions = targets.positions[:n]
    ref = _middle_executed_step(execute, p)
    azimuth_sigma = angular_sigma(rig, positions, lam, camera_positions)[:, :, ref, 1]  # (m, n)
    cam = azimuth_sigma.argmax(axis=0)
    sigma = azimuth_sigma[cam, np.arange(n)]
    swept = np.flatnonzero(sigma > threshold * 0.5 * rig.fov[cam, 1])
    swept = swept[targets.not_searched(n)[swept]]
    if swept.size == 0:
        return targets
    centre = rig.camera_positions(p, camera_positions)[cam[swept]]  # (W, p, 3)
    d = positions[swept] - centre
    offsets = step * np.arange(1, points + 1)
    angles = np.concatenate([offsets, -offsets])  # (2S,)
    cos, sin = np.cos(angles)[None, :, None], np.sin(angles)[None, :, None]
    turned = np.stack(
        [
            cos * d[:, None, :, 0] - sin * d[:, None, :, 2],
            np.broadcast_to(d[:, None, :, 1], (swept.size, angles.size, p)),
            sin * d[:, None, :, 0] + cos * d[:, None, :, 2],
        ],
        axis=-1,
    )  # (W, 2S, p, 3)
    points_xyz = (centre[:, None] + turned).reshape(-1, p, 3)
    density = np.exp(-0.5 * (angles[None, :] / sigma[swept, None]) ** 2)  # (W, 2S)
    total = 1.0 + density.sum(axis=1)
    share = targets.share.copy()
    share[swept] = 1.0 / total
    return SearchTargets(
        positions=np.concatenate([targets.positions, points_xyz], axis=0),
        objects=np.concatenate([targets.objects, np.repeat(swept, angles.size)]),
        share=np.concatenate([share, (density / total[:, None]).ravel()]),
        searched=targets.searched,
        swept=swept,
    )
