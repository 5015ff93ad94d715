"""Independent checkers for plans, written without the package's geometry or model code.

Plain Python loops and ``math`` on purpose: these are the referee, not the player.
"""

from __future__ import annotations

import math

import numpy as np


def direction(camera, obj, mount):
    """Local (elevation, azimuth) of ``obj`` seen from ``camera`` with mount (c_phi, c_theta),
    or None when the object sits at the camera."""
    dx, dy, dz = (float(obj[a]) - float(camera[a]) for a in range(3))
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length == 0.0:
        return None
    return math.asin(max(-1.0, min(1.0, dy / length))) - mount[0], math.atan2(dz, dx) - mount[1]


def angular_error(target, pointing):
    """(ε_phi, ε_theta) with the azimuth difference taken modulo 2π into [-π, π)."""
    e_theta = (target[1] - pointing[1] + math.pi) % (2 * math.pi) - math.pi
    return target[0] - pointing[0], e_theta


def assert_plan_valid(plan, rig, state, objects, dt, tol=1e-6, camera_positions=None):
    """docs/method.md §2 dynamics, the fixed step 0, every bound, and every ``sees`` being real geometry."""
    m, p, _ = plan.angles.shape
    n = objects.shape[0]
    assert plan.rates.shape == plan.accels.shape == (m, p, 2)
    assert plan.sees.shape == (m, n, p) and plan.sees.dtype == np.bool_
    for i in range(m):
        for a in range(2):
            assert abs(plan.angles[i, 0, a] - state.angles[i, a]) <= tol
            assert abs(plan.rates[i, 0, a] - state.rates[i, a]) <= tol
            assert abs(plan.accels[i, 0, a] - state.accels[i, a]) <= tol
            for k in range(p):
                for values, lim in (
                    (plan.angles, rig.angle_limits),
                    (plan.rates, rig.rate_limits),
                    (plan.accels, rig.accel_limits),
                ):
                    assert lim[i, a, 0] - tol <= values[i, k, a] <= lim[i, a, 1] + tol, (i, k, a)
                if k + 1 < p:
                    x, v, acc = plan.angles[i, k, a], plan.rates[i, k, a], plan.accels[i, k, a]
                    assert abs(plan.angles[i, k + 1, a] - (x + dt * v + 0.5 * dt * dt * acc)) <= tol
                    assert abs(plan.rates[i, k + 1, a] - (v + dt * acc)) <= tol
    for i, j, k in zip(*np.nonzero(plan.sees)):
        cam = rig.positions[i] if camera_positions is None else camera_positions[i, k]
        d = direction(cam, objects[j, k], rig.mount[i])
        assert d is not None, f"sees[{i},{j},{k}] but the object is at the camera"
        e_phi, e_theta = angular_error(d, plan.angles[i, k])
        assert abs(e_phi) <= rig.fov[i, 0] / 2 and abs(e_theta) <= rig.fov[i, 1] / 2, (i, j, k, e_phi, e_theta)


def paper_value(sees, weights):
    """Σ_j max_k w[j,k] over the steps some camera sees j (each object pays once), plain loops."""
    m, n, p = sees.shape
    total = 0.0
    for j in range(n):
        best = 0.0
        for k in range(p):
            if any(sees[i, j, k] for i in range(m)):
                best = max(best, weights[j, k])
        total += best
    return total


def _dynamics_constraints(p, dt):
    """``linprog``'s equality constraints for docs/method.md §2 over one axis's x_k, v_k, a_k (in that
    order), written from the equations; none for one step."""
    rows = np.zeros((2 * (p - 1), 3 * p))
    for k in range(p - 1):
        rows[2 * k, [k + 1, k, p + k, 2 * p + k]] = 1.0, -1.0, -dt, -0.5 * dt * dt
        rows[2 * k + 1, [p + k + 1, p + k, 2 * p + k]] = 1.0, -1.0, -dt
    return {"A_eq": rows, "b_eq": np.zeros(len(rows))} if len(rows) else {}


def kinematically_feasible(rig, state, p, dt):
    """Whether any trajectory of p steps from ``state`` meets docs/method.md §2 and the bounds: an LP
    over angles, rates and accelerations only, written here from the equations (scipy)."""
    from scipy.optimize import linprog

    for i in range(rig.m):
        for a in range(2):  # the axes are independent
            nv = 3 * p  # x_k, v_k, a_k
            lims = [rig.angle_limits[i, a], rig.rate_limits[i, a], rig.accel_limits[i, a]]
            init = [state.angles[i, a], state.rates[i, a], state.accels[i, a]]
            bounds = []
            for q in range(3):
                for k in range(p):
                    bounds.append((init[q], init[q]) if k == 0 else tuple(lims[q]))
            res = linprog(np.zeros(nv), **_dynamics_constraints(p, dt), bounds=bounds, method="highs")
            if res.status != 0:
                return False
    return True


def axis_window_lp(dt, limits, initial, intervals, k):
    """(lowest, highest) angle at step ``k`` of a 1-D double-integrator trajectory (docs/method.md §2)
    from ``initial`` (angle, rate, fixed first acceleration) inside ``limits`` ((3, 2): angle,
    rate, acceleration; not applied at step 0) with the angle at step q inside ``intervals[q]``;
    None when there is no such trajectory. Two LPs written from the equations (scipy)."""
    from scipy.optimize import linprog

    p = len(intervals)
    nv = 3 * p
    bounds = []
    for q in range(3):
        for s in range(p):
            if s == 0:
                lo, hi = (initial[q], initial[q])
            else:
                lo, hi = limits[q]
            if q == 0:
                lo, hi = max(lo, intervals[s][0]), min(hi, intervals[s][1])
            bounds.append((lo, hi))
    if any(lo > hi for lo, hi in bounds):
        return None
    eq = _dynamics_constraints(p, dt)
    out = []
    for sense in (1.0, -1.0):
        c = np.zeros(nv)
        c[k] = sense
        res = linprog(c, **eq, bounds=bounds, method="highs")
        if res.status != 0:
            return None
        out.append(sense * res.fun)
    return out[0], out[1]


def run_checked_loop(ctrl, world, steps, dt):
    """Run the receding horizon ``ctrl`` on ``world`` for ``steps`` steps, every plan it makes
    checked by :func:`assert_plan_valid` from the state it was made in."""
    for _ in range(steps):
        if ctrl.replan_due:
            start = ctrl.state
            assert_plan_valid(ctrl.replan(), world.rig, start, ctrl.last_problem[1], dt)
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
