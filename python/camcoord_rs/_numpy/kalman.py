"""NumPy twin of ``rust/src/kalman.rs``: the constant-acceleration Kalman bank (docs/method.md §6)."""

from __future__ import annotations

import numpy as np

POSITION = np.array([0, 3, 6])


def transition(dt: float) -> np.ndarray:
    """K = blockdiag(F1, F1, F1), F1 = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]."""
    f1 = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    return np.kron(np.eye(3), f1)


def process_noise(dt: float, accel_noise_var: float) -> np.ndarray:
    """Q = σ² Σ_i K_i K_iᵀ, K_i = (dt²/2, dt, 1) on axis i."""
    g = np.array([0.5 * dt * dt, dt, 1.0])
    return np.kron(np.eye(3), accel_noise_var * np.outer(g, g))


def predict(means, covs, f, q):
    """One step for all filters: x ← F x, P ← F P Fᵀ + Q."""
    return means @ f.T, f @ covs @ f.T + q


def update(means, covs, mask, z, meas_var):
    """Position update (filterpy's arithmetic, Joseph form) of the filters with ``mask``."""
    means, covs = means.copy(), covs.copy()
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return means, covs
    x, p = means[idx], covs[idx]
    pht = p[:, :, POSITION]  # P Hᵀ, (k, 9, 3)
    s = pht[:, POSITION, :] + meas_var * np.eye(3)
    k = pht @ np.linalg.inv(s)
    y = z[idx] - x[:, POSITION]
    means[idx] = x + np.einsum("kij,kj->ki", k, y)
    i_kh = np.broadcast_to(np.eye(9), p.shape).copy()
    i_kh[:, :, POSITION] -= k
    covs[idx] = i_kh @ p @ np.swapaxes(i_kh, 1, 2) + meas_var * (k @ np.swapaxes(k, 1, 2))
    return means, covs


def forecast(means, covs, f, q, steps: int):
    """Positions (n, steps, 3), position covariances (n, steps, 3, 3), λ_max (n, steps).

    Step 0 is the current estimate. The loop runs over the horizon only; every step is
    batched over all filters.
    """
    n = means.shape[0]
    pos = np.empty((n, steps, 3))
    pos_cov = np.empty((n, steps, 3, 3))
    x, p = means, covs
    for k in range(steps):
        if k > 0:
            x, p = predict(x, p, f, q)
        pos[:, k] = x[:, POSITION]
        pos_cov[:, k] = p[:, POSITION[:, None], POSITION[None, :]]
    return pos, pos_cov, lambda_max(pos_cov)


def lambda_max(mats: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric 3×3 matrix in ``mats`` (..., 3, 3)."""
    if mats.size == 0:
        return np.zeros(mats.shape[:-2])
    return np.linalg.eigvalsh(mats)[..., -1]
