"""Candidate plans: a kinematically valid trajectory and what it earns in the paper's objective
(each object paid its best weight among the steps some camera sees it, eqs. (28) and (40))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import in_view_of_angles
from .kinematics import (
    PLAN_TOLERANCE,
    brake_into_braking_set,
    braking_accels,
    clip_to_bounds,
    in_braking_set,
    integrate,
    kinematic_violation,
)
from .milp import MilpModel
from .rig import CameraRig, CameraState


def value_of_seen(seen, weights: np.ndarray) -> float:
    """What ``seen`` (n, p) earns under (40): each object its best seen weight; 0 without objects."""
    return float(np.where(seen, weights, 0.0).max(axis=1, initial=0.0).sum())


def plan_value(sees: np.ndarray, weights: np.ndarray) -> float:
    """Objective (28) of a plan: each object pays, per (40), its best weight among the steps at
    which some camera sees it (``sees`` (m, n, p), ``weights`` (n, p))."""
    return value_of_seen(np.asarray(sees).any(axis=0), weights)


@dataclass(frozen=True)
class Candidate:
    """A kinematically valid trajectory and what it earns in the paper objective."""

    angles: np.ndarray
    rates: np.ndarray
    accels: np.ndarray
    sees: np.ndarray
    value: float
    source: str


@dataclass(frozen=True)
class Prepared:
    """A cycle's model, its best known valid trajectory and the start handed to the solver."""

    rig: CameraRig
    state: CameraState
    value: object  # sees -> objective
    dt: float
    model: MilpModel
    incumbent: Candidate | None  # None: no valid trajectory known before solving
    start: np.ndarray | None
    # what solution_from_trajectory needs to turn a trajectory into a start for a restricted model
    weights: np.ndarray
    fov_margin: float
    look_margin: np.ndarray | None


def plan_valuer(weights: np.ndarray):
    """sees (m, n, p) -> :func:`plan_value` with these weights."""
    return lambda sees: value_of_seen(sees.any(axis=0), weights)


def candidate(rig, state, accels, dt, model, value, source) -> Candidate | None:
    """The trajectory of ``accels`` (step 0 set to the state's), or None if it is not valid.
    A trajectory that ends outside the braking set brakes from its last step inside it
    (:func:`~camcoord_rs.kinematics.brake_into_braking_set`), so every plan leaves the next cycle
    a valid one. What it sees is judged on the local angles ``model`` was built from (no second
    transform)."""
    accels = np.clip(
        np.array(accels, dtype=np.float64), rig.accel_limits[:, None, :, 0], rig.accel_limits[:, None, :, 1]
    )
    accels[:, 0] = state.accels
    angles, rates = clip_to_bounds(rig, *integrate(state, accels, dt))
    if kinematic_violation(rig, state, angles, rates, accels, dt) > PLAN_TOLERANCE:
        return None
    if not in_braking_set(model.braking_set, rig.m, angles[:, -1:], rates[:, -1:]).all():
        # the next cycle must find a valid plan from wherever this one leaves the cameras
        accels = brake_into_braking_set(rig, model.braking_set, angles, rates, accels, dt)
        angles, rates = clip_to_bounds(rig, *integrate(state, accels, dt))
        if kinematic_violation(rig, state, angles, rates, accels, dt) > PLAN_TOLERANCE:
            return None
    if accels.shape[1] > 1:
        # the last acceleration moves nothing within the plan; make it the braking one, so that the
        # plan's last state, acceleration included, is one the next cycle can start from
        accels[:, -1] = braking_accels(rig, angles[:, -1], rates[:, -1], 1, dt)[:, 0]
    sees = in_view_of_angles(rig, model.angles, model.viewable, angles)
    return Candidate(angles, rates, accels, sees, value(sees), source)


def solver_candidate(prep: Prepared, x: np.ndarray) -> Candidate | None:
    """The trajectory of a solver's column vector, re-integrated from its accelerations (clipped
    into their bounds): the dynamics then hold to rounding, not to the solver's tolerance."""
    lay = prep.model.layout
    i, a, k = np.ix_(np.arange(lay.m), np.arange(2), np.arange(lay.p))
    accels = np.transpose(x[lay.cont(i, a, 2, k)], (0, 2, 1))
    return candidate(prep.rig, prep.state, accels, prep.dt, prep.model, prep.value, "solver")
