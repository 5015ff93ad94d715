"""NumPy twin of ``rust/src/geometry.rs``: local angles (docs/method.md §3) and azimuth unwrapping."""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def local_angles(cameras: np.ndarray, mount: np.ndarray, objects: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Raw local angles (m, n, p, 2) and the viewable mask (m, n, p).

    ``cameras`` (m, p, 3), ``mount`` (m, 2), ``objects`` (n, p, 3). Eq. (34)'s
    ``asin(δ_y / l)`` is evaluated as ``atan2(δ_y, √(δ_x² + δ_z²))`` — the same angle, but
    accurate near the nadir, where asin's argument is ill-conditioned — and eq. (35)'s
    ``atan2(δ_z / l, δ_x / l)`` as ``atan2(δ_z, δ_x)``. An object exactly at a camera gets the
    angles of the zero direction and is not viewable.
    """
    delta = objects[None, :, :, :] - cameras[:, None, :, :]  # (m, n, p, 3)
    h2 = delta[..., 0] * delta[..., 0] + delta[..., 2] * delta[..., 2]
    viewable = h2 + delta[..., 1] * delta[..., 1] > 0
    out = np.empty(delta.shape[:3] + (2,))
    out[..., 0] = np.arctan2(delta[..., 1], np.sqrt(h2)) - mount[:, None, None, 0]
    out[..., 1] = np.arctan2(delta[..., 2], delta[..., 0]) - mount[:, None, None, 1]
    return out, viewable


def unwrap_azimuth(angles: np.ndarray, theta0: np.ndarray) -> np.ndarray:
    """Copy of ``angles`` (m, n, p, 2) with each azimuth series unwrapped along p and shifted
    by whole turns to start nearest ``theta0`` (m,). Same integer turn counting as Rust."""
    out = np.array(angles, dtype=np.float64, copy=True)
    if out.shape[2] == 0:
        return out
    theta = out[..., 1]
    shift = np.floor((theta0[:, None] - theta[:, :, 0]) / TWO_PI + 0.5)
    jumps = -np.floor(np.diff(theta, axis=2) / TWO_PI + 0.5)
    turns = np.concatenate([shift[..., None], shift[..., None] + np.cumsum(jumps, axis=2)], axis=2)
    out[..., 1] = theta + TWO_PI * turns
    return out
