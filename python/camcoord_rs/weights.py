"""What a look is worth in the improved mode, and how far inside the view it must stay.

The paper weighs a look at object j at step k by λ_max of its predicted position covariance
(:func:`~camcoord_rs.paper_weights`, eq. (41)). The improved mode weighs the same uncertainty
on a log scale that favours the executed steps (:func:`executed_weights`), raises the weight of
objects whose angles are uncertain because they are near a camera's vertical axis
(:func:`near_factor`), and keeps each planned look a few predicted angular standard deviations
inside the view (:func:`angular_margin`). docs/method.md §9.
"""

from __future__ import annotations

import numpy as np

from ._validate import finite_array, nonnegative_scalar
from .rig import CameraRig

#: Margins inside the view are at most this fraction of the half view (per axis): beyond it a
#: look at an uncertain object would leave no room to place the object at all.
MAX_MARGIN_FRACTION = 0.6


def executed_weights(lam: np.ndarray, execute: int, late_weight: float, scale: float, decay: float = 0.0) -> np.ndarray:
    """(n, p) weights from λ_max of the predicted position covariance at each step.

    A look weighs log(1 + λ_max / ``scale``): every further growth of the uncertainty still
    counts, but a lost object (λ_max in the thousands) weighs only a few times a tracked one, so
    it does not make the planner give up every other object. Steps after ``execute`` (never
    executed: the next cycle replans them) are scaled by ``late_weight``; with ``decay`` d, step
    k of p also by 1 − d·k/(p − 1), so that of two looks at an object the earlier pays more (as
    the paper's (p + 1 − k) factor does).
    """
    lam = np.asarray(lam, dtype=np.float64)
    w = np.log1p(np.maximum(lam, 0.0) / scale)
    if decay and w.shape[1] > 1:
        w = w * (1.0 - decay * np.arange(w.shape[1]) / (w.shape[1] - 1))
    w[:, execute + 1 :] *= late_weight
    return np.maximum(w, 1e-12)


def relative_to_cameras(rig: CameraRig, positions: np.ndarray, camera_positions=None) -> np.ndarray:
    """(m, n, p, 3) each object's predicted position relative to each camera."""
    cams = rig.camera_positions(positions.shape[1], camera_positions)
    return positions[None, :, :, :] - cams[:, None, :, :]


def angular_sigma(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, camera_positions=None) -> np.ndarray:
    """(m, n, p, 2) predicted angular standard deviations (rad) of each object seen from each
    camera, (elevation, azimuth).

    A position error of standard deviation σ = √λ_max moves the elevation by about σ / l
    (l the distance) but the azimuth by σ / r, r the horizontal distance: under a camera
    looking down the azimuth of a nearby object is very uncertain.
    """
    positions = finite_array("positions", positions, (None, None, 3))
    lam = finite_array("lam", lam, positions.shape[:2])
    delta = relative_to_cameras(rig, positions, camera_positions)
    dist = np.linalg.norm(delta, axis=-1)
    horizontal = np.hypot(delta[..., 0], delta[..., 2])
    return np.sqrt(np.maximum(lam, 0.0))[None, :, :, None] / np.maximum(np.stack([dist, horizontal], -1), 1e-9)


def angular_margin(
    rig: CameraRig,
    positions: np.ndarray,
    lam: np.ndarray,
    sigmas: float,
    max_fraction: float,
    camera_positions=None,
    min_fraction: float = 0.0,
) -> np.ndarray:
    """(m, n, p, 2) margins: ``sigmas`` times the predicted angular standard deviation seen
    from each camera (:func:`angular_sigma`), per axis, at least ``min_fraction`` and at most
    ``max_fraction`` of that axis's half view."""
    half = 0.5 * rig.fov[:, None, None, :]
    return np.clip(
        sigmas * angular_sigma(rig, positions, lam, camera_positions), min_fraction * half, max_fraction * half
    )


def near_factor(rig: CameraRig, positions: np.ndarray, near_distance: float, camera_positions=None) -> np.ndarray:
    """(n, p) factor max(1, (near_distance / d)²), d the largest horizontal distance of each
    object from a camera.

    An azimuth error is the position error over the horizontal distance (the view's box test is
    ill-conditioned under and above a camera), and the camera with the largest horizontal
    distance sees the azimuth best; λ_max times this factor is the object's position variance
    seen as an angle, scaled to ``near_distance``: what decides whether a look at it hits.
    """
    positions = finite_array("positions", positions, (None, None, 3))
    near_distance = nonnegative_scalar("near_distance", near_distance, "off")
    delta = relative_to_cameras(rig, positions, camera_positions)
    dist = np.hypot(delta[..., 0], delta[..., 2]).max(axis=0)
    return np.maximum(1.0, (near_distance / np.maximum(dist, 1e-9)) ** 2)
