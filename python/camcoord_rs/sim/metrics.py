"""The per-step tracking metrics (49)–(52) of the paper, over the a-priori estimates."""

from __future__ import annotations

import numpy as np

from .._numpy.kalman import lambda_max

METRIC_NAMES = ("mean_rel_error", "max_error", "mean_lambda_max", "max_lambda_max")

#: An object is tracked while λ_max of its position covariance is at most this (issue 5).
TRACKED = 10.0


def tracked_share(lam: np.ndarray) -> float:
    """Share of the objects tracked at one step, from their λ_max(P) (n,): those ≤ :data:`TRACKED`."""
    return float(np.mean(lam <= TRACKED)) if len(lam) else 1.0


def step_metrics(true_pos: np.ndarray, est_pos: np.ndarray, pos_cov: np.ndarray) -> dict[str, float]:
    """Metrics of one step.

    Parameters
    ----------
    true_pos, est_pos : (n, 3) arrays
        Actual and a-priori estimated positions.
    pos_cov : (n, 3, 3) array
        A-priori position covariances (SPEC §8 **decision**: λ_max of the 3×3 position block,
        the same quantity the weights (41) use).

    Returns
    -------
    dict
        ``mean_rel_error`` (49) = mean ‖x̂ − x‖ / (1 + ‖x‖); ``max_error`` (50) = max ‖x̂ − x‖;
        ``mean_lambda_max`` (51) and ``max_lambda_max`` (52) over λ_max(P); and
        ``tracked_share``, the share of objects tracked (:func:`tracked_share`), not one of the
        paper's metrics (:data:`METRIC_NAMES`).
    """
    err = np.linalg.norm(est_pos - true_pos, axis=1)
    lam = lambda_max(pos_cov)
    return {
        "mean_rel_error": float(np.mean(err / (1.0 + np.linalg.norm(true_pos, axis=1)))),
        "max_error": float(err.max()),
        "mean_lambda_max": float(lam.mean()),
        "max_lambda_max": float(lam.max()),
        "tracked_share": tracked_share(lam),
    }
