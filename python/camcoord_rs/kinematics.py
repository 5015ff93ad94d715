"""Kinematically valid trajectories: the double integrator of docs/method.md §2 and
the bounds, and the braking plan every fallback ends in."""

from __future__ import annotations

import numpy as np

from .rig import CameraRig, CameraState

#: Absolute tolerance to which every returned plan meets the kinematics and the bounds.
PLAN_TOLERANCE = 1e-6


def integrate(state: CameraState, accels: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Angles and rates (m, p, 2) from the current state and accelerations (m, p, 2), docs/method.md §2."""
    # The recursion x_{k+1} = (x_k + Δt·v_k) + ½Δt²·a_k, v_{k+1} = v_k + Δt·a_k as running sums:
    # `accumulate` adds strictly in order, so interleaving the two terms of each angle step gives
    # the same additions in the same order as a loop over k, to the bit, without a Python loop.
    m, p, _ = accels.shape
    steps = np.empty((m, p, 2))
    steps[:, 0] = state.rates
    steps[:, 1:] = dt * accels[:, :-1]
    rates = np.add.accumulate(steps, axis=1)
    terms = np.empty((m, 2 * p - 1, 2))
    terms[:, 0] = state.angles
    terms[:, 1::2] = dt * rates[:, :-1]
    terms[:, 2::2] = 0.5 * dt * dt * accels[:, :-1]
    return np.ascontiguousarray(np.add.accumulate(terms, axis=1)[:, ::2]), rates


def clip_to_bounds(rig: CameraRig, angles: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles and rates clipped into the rig's bounds after step 0.

    Re-integration can leave a value an ulp outside a bound it touches; the next cycle starts
    from such a state and must find it inside. The clip moves values by rounding error only
    (far below :data:`PLAN_TOLERANCE`), which :func:`kinematic_violation` then confirms.
    """
    angles, rates = angles.copy(), rates.copy()
    angles[:, 1:] = np.clip(angles[:, 1:], rig.angle_limits[:, None, :, 0], rig.angle_limits[:, None, :, 1])
    rates[:, 1:] = np.clip(rates[:, 1:], rig.rate_limits[:, None, :, 0], rig.rate_limits[:, None, :, 1])
    return angles, rates


def braking_plan_accels(rig: CameraRig, state: CameraState, p: int, dt: float) -> np.ndarray:
    """Accelerations (m, p, 2) that bring every camera to rest as fast as its limits allow.

    Each step takes the acceleration that stops the rate, unless the next angle would then leave
    its bounds: near a bound it decelerates harder, as much as needed (and allowed) to stay
    inside. With zero initial rates and accelerations this is the "hold still" plan of docs/method.md §5.
    """
    lo, hi = rig.accel_limits[..., 0], rig.accel_limits[..., 1]
    x_lo, x_hi = rig.angle_limits[..., 0], rig.angle_limits[..., 1]
    h = 0.5 * dt * dt
    accels = np.zeros((rig.m, p, 2))
    accels[:, 0] = state.accels
    angle = state.angles + dt * state.rates + h * state.accels
    rate = state.rates + dt * state.accels
    for k in range(1, p):
        a = np.clip(-rate / dt, lo, hi)
        drift = angle + dt * rate
        # the smallest / largest acceleration that keeps the next angle inside its bounds
        a = np.maximum(a, np.minimum((x_lo - drift) / h, hi))
        a = np.minimum(a, np.maximum((x_hi - drift) / h, lo))
        accels[:, k] = a
        angle = drift + h * a
        rate = rate + dt * a
    return accels


def kinematic_violation(rig: CameraRig, state: CameraState, angles, rates, accels, dt: float) -> float:
    """Largest violation (absolute) of docs/method.md §2, the fixed step 0 and the rig's bounds."""
    worst = 0.0
    worst = max(worst, np.abs(angles[:, 0] - state.angles).max(initial=0.0))
    worst = max(worst, np.abs(rates[:, 0] - state.rates).max(initial=0.0))
    worst = max(worst, np.abs(accels[:, 0] - state.accels).max(initial=0.0))
    pred_angle = angles[:, :-1] + dt * rates[:, :-1] + 0.5 * dt * dt * accels[:, :-1]
    pred_rate = rates[:, :-1] + dt * accels[:, :-1]
    worst = max(worst, np.abs(angles[:, 1:] - pred_angle).max(initial=0.0))
    worst = max(worst, np.abs(rates[:, 1:] - pred_rate).max(initial=0.0))
    for values, lim in ((angles, rig.angle_limits), (rates, rig.rate_limits), (accels, rig.accel_limits)):
        lo, hi = lim[:, None, :, 0], lim[:, None, :, 1]
        worst = max(worst, np.maximum(lo - values, 0).max(initial=0.0), np.maximum(values - hi, 0).max(initial=0.0))
    return float(worst)


def hopeless_state_message(rig: CameraRig, state: CameraState, angles, rates) -> str:
    """Why no plan from ``state`` can stay inside the bounds (the braking plan leaves them)."""
    for name, values, lim in (("rate", rates, rig.rate_limits), ("angle", angles, rig.angle_limits)):
        lo, hi = lim[:, None, :, 0], lim[:, None, :, 1]
        bad = np.argwhere((values < lo - PLAN_TOLERANCE) | (values > hi + PLAN_TOLERANCE))
        if bad.size:
            i, k, a = bad[0]
            return (
                f"state: no kinematically valid plan exists from this state: the solver found none, and braking "
                f"as hard as the limits allow, camera {i}'s {name} on axis {('phi', 'theta')[a]} reaches "
                f"{values[i, k, a]:.6g} at "
                f"step {k}, outside [{lim[i, a, 0]}, {lim[i, a, 1]}] (initial rate {state.rates[i, a]}, "
                f"acceleration {state.accels[i, a]})"
            )
    return "state: no kinematically valid plan exists from this state"
