"""Observation policies: what each planning cycle asks the MILP to do.

``paper`` is the paper's formulation: weights (41), each object paid once per cycle, looks
allowed up to the edge of the view. ``improved`` changes only what the planner asks for:

* **weights for what gets executed** — a look at step k pays λ_max(P[k]), the uncertainty it
  removes, but only steps 1..e are ever executed (the plan is replaced after e steps), so later
  steps pay a small fraction (``late_weight``) that only steers the cameras toward what comes next;
* **a margin inside the view** — each planned look keeps the object ``margin_sigmas`` predicted
  angular standard deviations inside the field of view (capped at ``max_margin_fraction`` of the
  half view), so that prediction errors of a few thousandths of a radian do not turn it into a
  miss, and very uncertain objects are looked for with the whole view rather than its edge;
* **several looks per cycle** — each object may pay off at up to ``max_looks`` steps.

Modes change only the planner; the simulated world is the same in every mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rig import CameraRig
from .tracking import paper_weights

MODES = ("paper", "improved")


@dataclass(frozen=True)
class ImprovedPolicy:
    """Parameters of the ``improved`` mode (defaults chosen by the capacity study, docs/tracking.md)."""

    late_weight: float = 0.05
    margin_sigmas: float = 1.0
    max_margin_fraction: float = 0.6
    max_looks: int = 1

    def __post_init__(self):
        if not 0 < self.late_weight <= 1:
            raise ValueError(f"late_weight: must lie in (0, 1], got {self.late_weight}")
        if self.margin_sigmas < 0:
            raise ValueError(f"margin_sigmas: must be >= 0, got {self.margin_sigmas}")
        if not 0 <= self.max_margin_fraction < 1:
            raise ValueError(f"max_margin_fraction: must lie in [0, 1), got {self.max_margin_fraction}")
        if self.max_looks < 1:
            raise ValueError(f"max_looks: must be >= 1, got {self.max_looks}")


def executed_weights(lam: np.ndarray, execute: int, late_weight: float) -> np.ndarray:
    """(n, p) weights: λ_max of the predicted position covariance at each step, steps after
    ``execute`` scaled by ``late_weight``."""
    w = np.array(lam, dtype=np.float64, copy=True)
    w[:, execute + 1:] *= late_weight
    return np.maximum(w, 1e-12)


def angular_margin(rig: CameraRig, positions: np.ndarray, lam: np.ndarray, sigmas: float, max_fraction: float,
                   camera_positions=None) -> np.ndarray:
    """(m, n, p) margins: ``sigmas`` · √λ_max / distance (the predicted angular standard
    deviation seen from each camera), capped at ``max_fraction`` of the smaller half view."""
    cams = rig.camera_positions(positions.shape[1], camera_positions)
    dist = np.linalg.norm(positions[None, :, :, :] - cams[:, None, :, :], axis=-1)
    sigma = np.sqrt(np.maximum(lam, 0.0))[None, :, :] / np.maximum(dist, 1e-9)
    cap = max_fraction * 0.5 * rig.fov.min(axis=1)[:, None, None]
    return np.minimum(sigmas * sigma, cap)


def cycle_inputs(mode: str, rig: CameraRig, positions, pos_cov, lam, execute: int,
                 policy: ImprovedPolicy | None = None, backend: str = "rust") -> dict:
    """Keyword arguments for :func:`camcoord_rs.plan` besides the geometry: ``weights`` and,
    in the improved mode, ``look_margin`` and ``max_looks``."""
    if mode == "paper":
        return {"weights": paper_weights(pos_cov, backend=backend)}
    if mode == "improved":
        pol = policy or ImprovedPolicy()
        return {
            "weights": executed_weights(lam, execute, pol.late_weight),
            "look_margin": angular_margin(rig, positions, lam, pol.margin_sigmas, pol.max_margin_fraction),
            "max_looks": pol.max_looks,
        }
    raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
