"""Kinematically valid trajectories: the double integrator of docs/method.md §2 and
the bounds, the braking plan every fallback ends in, and the braking set every plan ends in.

**Recursive feasibility.** A plan meets the bounds over its p steps; the next cycle starts e
steps in and plans p steps further. So every plan this package returns ends (at its last step) in
the *braking set*: the states (angle, rate) from which braking as hard as the limits allow keeps
the angle within its bounds (:func:`braking_set_rows`, :func:`in_braking_set`). From there the
plan shifted by e steps and extended by braking is valid for the next cycle, and ends in the set
again: whatever the objects do, the controller never reaches a state from which no valid plan
exists (docs/method.md §10).
"""

from __future__ import annotations

import functools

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


def braking_accels(rig: CameraRig, angles, rates, steps: int, dt: float) -> np.ndarray:
    """Accelerations (m, steps, 2) that bring every camera from angles and rates (m, 2), with this
    step's acceleration still free, to rest as fast as its limits allow.

    Each step takes the acceleration that stops the rate, unless the next angle would then leave
    its bounds: near a bound it decelerates harder, as much as needed (and allowed) to stay
    inside."""
    lo, hi = rig.accel_limits[..., 0], rig.accel_limits[..., 1]
    x_lo, x_hi = rig.angle_limits[..., 0], rig.angle_limits[..., 1]
    h = 0.5 * dt * dt
    accels = np.zeros((rig.m, steps, 2))
    angle, rate = np.array(angles, dtype=np.float64), np.array(rates, dtype=np.float64)
    for k in range(steps):
        a = np.clip(-rate / dt, lo, hi)
        drift = angle + dt * rate
        # the smallest / largest acceleration that keeps the next angle inside its bounds
        a = np.maximum(a, np.minimum((x_lo - drift) / h, hi))
        a = np.minimum(a, np.maximum((x_hi - drift) / h, lo))
        accels[:, k] = a
        angle = drift + h * a
        rate = rate + dt * a
    return accels


def braking_plan_accels(rig: CameraRig, state: CameraState, p: int, dt: float) -> np.ndarray:
    """Accelerations (m, p, 2) that bring every camera to rest as fast as its limits allow, from
    the next step on (the current step's acceleration is the state's): :func:`braking_accels`.
    With zero initial rates and accelerations this is the "hold still" plan of docs/method.md §5."""
    h = 0.5 * dt * dt
    angle = state.angles + dt * state.rates + h * state.accels
    rate = state.rates + dt * state.accels
    first = np.asarray(state.accels, dtype=np.float64)[:, None, :]
    return np.concatenate([first, braking_accels(rig, angle, rate, p - 1, dt)], axis=1)


def stopping_distance(rate, decel, dt: float):
    """How far an axis moving at ``rate`` >= 0 travels while braking at ``decel`` > 0 from the next
    step on (the acceleration of the current step free), as :func:`braking_plan_accels` brakes:
    ``-decel`` until the rate is below ``decel·dt``, then the acceleration that stops it. With the
    rates v, v − δ, …, v − (N − 1)δ, 0 (δ = decel·dt, N = ⌈v/δ⌉) the steps travel
    dt·(v_k + v_{k+1})/2, so the distance is dt·((N − ½)·v − δ·N(N − 1)/2): piecewise linear and
    convex in v. ``decel`` 0 (the axis cannot slow down) gives inf for every positive rate."""
    rate = np.maximum(np.asarray(rate, dtype=np.float64), 0.0)
    decel = np.asarray(decel, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # huge dt: inf, the axis cannot brake
        delta = decel * dt
        n = np.where(delta > 0, np.ceil(rate / np.where(delta > 0, delta, 1.0)), np.inf)
        dist = dt * ((n - 0.5) * rate - delta * n * (n - 1) / 2)
    return np.where(rate > 0, np.where(delta > 0, dist, np.inf), 0.0)


def braking_set_rows(rig: CameraRig, dt: float, max_pieces: int = 64) -> np.ndarray:
    """The braking set as linear rows on one step's angle x and rate v, per camera and axis:
    (camera, axis, cx, cv, b) for each row cx·x + cv·v <= b, as an (r, 5) array.

    The stopping distance is piecewise linear and convex in the rate (:func:`stopping_distance`),
    so "x + d(v) <= upper bound" is the intersection of one half-plane per piece, and the same
    for the lower bound with the rate's sign turned. Beyond ``max_pieces`` pieces the rows are the
    chords of a coarser partition, which lie above d: a slightly smaller set, never a larger one.
    No row cuts off a state moving away from its bound (every chord's slope is at least d(v)/v).
    The rows depend on the bounds and dt alone and are kept for the rigs seen last (read-only)."""
    bounds = np.ascontiguousarray(rig.bounds, dtype=np.float64)
    return _braking_set_rows(bounds.tobytes(), rig.m, float(dt), int(max_pieces))


@functools.lru_cache(maxsize=256)
def _braking_set_rows(bounds_bytes: bytes, m: int, dt: float, max_pieces: int) -> np.ndarray:
    bounds = np.frombuffer(bounds_bytes, dtype=np.float64).reshape(m, 3, 2, 2)
    rows = []
    for i in range(m):
        for axis in range(2):
            x_lo, x_hi = bounds[i, 0, axis]
            v_lo, v_hi = bounds[i, 1, axis]
            a_lo, a_hi = bounds[i, 2, axis]
            # in the coordinates y = s·x, u = s·v, braking from u > 0 must stop at y <= bound
            for sign, vmax, decel, bound in ((1.0, v_hi, -a_lo, x_hi), (-1.0, -v_lo, a_hi, -x_lo)):
                if vmax <= 0:  # the rate never points this way
                    continue
                if decel <= 0:  # it can never slow down this way: it must not move this way
                    rows.append((i, axis, 0.0, sign, 0.0))
                    continue
                delta = decel * dt
                count = int(np.ceil(vmax / delta))
                knots = np.unique(np.round(np.linspace(0, count, min(count, max_pieces) + 1)).astype(np.int64))
                u = knots * delta
                d = stopping_distance(u, decel, dt)
                for c, d0, u0 in zip(np.diff(d) / np.diff(u), d[:-1], u[:-1]):
                    # y + d0 + c·(u − u0) <= bound
                    rows.append((i, axis, sign, sign * c, bound - d0 + c * u0))
    out = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    out.flags.writeable = False
    return out


def braking_margin(rows: np.ndarray, m: int, angles, rates) -> np.ndarray:
    """(m, k) how far each camera's states (``angles``, ``rates`` (m, k, 2)) lie inside the braking
    set of ``rows`` (:func:`braking_set_rows`): the smallest slack over its rows, negative outside."""
    angles, rates = np.asarray(angles, dtype=np.float64), np.asarray(rates, dtype=np.float64)
    out = np.full((m, angles.shape[1]), np.inf)
    if len(rows):
        i, axis = rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64)
        slack = rows[:, 4, None] - rows[:, 2, None] * angles[i, :, axis] - rows[:, 3, None] * rates[i, :, axis]
        np.minimum.at(out, i, slack)
    return out


def in_braking_set(rows: np.ndarray, m: int, angles, rates, tol: float = 0.0) -> np.ndarray:
    """(m, k) bool: camera i's state k lies in the braking set of ``rows`` (to ``tol``)."""
    return braking_margin(rows, m, angles, rates) >= -tol


def brake_into_braking_set(rig: CameraRig, rows: np.ndarray, angles, rates, accels, dt: float) -> np.ndarray:
    """``accels`` (m, p, 2) of a valid trajectory (``angles``, ``rates``) changed so that it ends in
    the braking set of ``rows`` (:func:`braking_set_rows`): each camera whose last state lies
    outside it brakes instead from the last step whose state lies inside (its looks up to that
    step are kept). A camera with no such step after the fixed step 0 is left as it is (no valid
    plan ends in the set from its state)."""
    out = np.array(accels, dtype=np.float64)
    p = out.shape[1]
    inside = in_braking_set(rows, rig.m, angles, rates)  # (m, p)
    for i in np.flatnonzero(~inside[:, -1]):
        steps = np.flatnonzero(inside[i, 1:]) + 1
        if steps.size == 0:
            continue
        k = int(steps[-1])
        out[i, k:] = braking_accels(rig, angles[:, k], rates[:, k], p - k, dt)[i]
    return out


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
