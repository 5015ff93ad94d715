"""The model's optimum against an independently written, plainly looped formulation of docs/method.md §5.

The oracle builds the MILP (28) with its own variable numbering, one global big-M and its own
azimuth unwrapping, straight from the equations, and solves it with scipy's ``milp``.
"""

import math

import numpy as np
import pytest
from checks import direction
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix

import camcoord_rs as cc
from scenarios import objects_near, paper_rig, weights_for


def oracle_optimum(rig, state, objects, weights, dt):
    m, n, p = rig.m, objects.shape[0], objects.shape[1]
    names = {}

    def var(*key):
        if key not in names:
            names[key] = len(names)
        return names[key]

    # local angles, then the azimuth made continuous and moved near the camera's azimuth
    o = {}
    for i in range(m):
        for j in range(n):
            series = []
            for k in range(p):
                d = direction(rig.positions[i], objects[j, k], rig.mount[i])
                series.append(d if d is not None else (0.0 - rig.mount[i][0], 0.0 - rig.mount[i][1]))
            thetas = [series[0][1]]
            for k in range(1, p):
                t = series[k][1]
                while t - thetas[-1] > math.pi:
                    t -= 2 * math.pi
                while t - thetas[-1] < -math.pi:
                    t += 2 * math.pi
                thetas.append(t)
            shift = 0.0
            while thetas[0] + shift - state.angles[i, 1] > math.pi:
                shift -= 2 * math.pi
            while thetas[0] + shift - state.angles[i, 1] < -math.pi:
                shift += 2 * math.pi
            for k in range(p):
                o[i, j, k] = (series[k][0], thetas[k] + shift)

    big_m = max(abs(v) for pair in o.values() for v in pair) + np.abs(rig.angle_limits).max() + 1.0
    lower, upper, integral, cost = {}, {}, {}, {}
    kinds = ("x", "v", "a")
    lims = {"x": rig.angle_limits, "v": rig.rate_limits, "a": rig.accel_limits}
    init = {"x": state.angles, "v": state.rates, "a": state.accels}
    for i in range(m):
        for ax in range(2):
            for q in kinds:
                for k in range(p):
                    c = var(q, i, ax, k)
                    lo, hi = (init[q][i, ax],) * 2 if k == 0 else (lims[q][i, ax, 0], lims[q][i, ax, 1])
                    lower[c], upper[c], integral[c] = lo, hi, 0
    for i in range(m):
        for j in range(n):
            for k in range(p):
                c = var("b", i, j, k)
                lower[c], upper[c], integral[c] = 0, 1, 1
    for j in range(n):
        for k in range(p):
            c = var("bt", j, k)
            lower[c], upper[c], integral[c] = 0, 1, 1
            cost[c] = -weights[j, k]  # scipy minimises

    rows, cols, vals, lb, ub = [], [], [], [], []

    def row(terms, lo, hi):
        r = len(lb)
        for c, v in terms:
            rows.append(r)
            cols.append(c)
            vals.append(v)
        lb.append(lo)
        ub.append(hi)

    for i in range(m):
        for j in range(n):
            for k in range(p):
                b = var("b", i, j, k)
                for ax in range(2):
                    half = rig.fov[i, ax] / 2
                    x = var("x", i, ax, k)
                    # o - x <= M + b (half - M)    and    -(o - x) <= M + b (half - M)
                    row([(x, -1.0), (b, big_m - half)], -np.inf, big_m - o[i, j, k][ax])
                    row([(x, 1.0), (b, big_m - half)], -np.inf, big_m + o[i, j, k][ax])
    for j in range(n):
        for k in range(p):
            row([(var("bt", j, k), 1.0)] + [(var("b", i, j, k), -1.0) for i in range(m)], -np.inf, 0.0)
        row([(var("bt", j, k), 1.0) for k in range(p)], -np.inf, 1.0)
    for i in range(m):
        for ax in range(2):
            for k in range(p - 1):
                row(
                    [
                        (var("x", i, ax, k + 1), 1.0),
                        (var("x", i, ax, k), -1.0),
                        (var("v", i, ax, k), -dt),
                        (var("a", i, ax, k), -dt * dt / 2),
                    ],
                    0.0,
                    0.0,
                )
                row([(var("v", i, ax, k + 1), 1.0), (var("v", i, ax, k), -1.0), (var("a", i, ax, k), -dt)], 0.0, 0.0)

    nv = len(names)
    a = coo_matrix((vals, (rows, cols)), shape=(len(lb), nv)).tocsr()
    res = milp(
        c=np.array([cost.get(c, 0.0) for c in range(nv)]),
        constraints=LinearConstraint(a, lb, ub),
        integrality=np.array([integral[c] for c in range(nv)]),
        bounds=Bounds([lower[c] for c in range(nv)], [upper[c] for c in range(nv)]),
        options={"mip_rel_gap": 0.0, "time_limit": 120},
    )
    assert res.status == 0, res.message
    return -res.fun


CASES = [(1, 3, 1), (2, 4, 2), (2, 6, 3), (3, 5, 4), (3, 6, 5)]


@pytest.mark.parametrize("m,n,seed", CASES)
def test_optimum_equals_the_independent_formulation(m, n, seed):
    p, dt = 30, 0.02
    rig = paper_rig(m, seed=seed)
    objects = objects_near(rig, n, p, seed=seed, spread=25.0)
    weights = weights_for(n, p, seed=seed)
    rng = np.random.default_rng(seed)
    state = cc.CameraState(rng.uniform(-0.3, 0.3, (m, 2)), rng.uniform(-1, 1, (m, 2)), np.zeros((m, 2)))
    want = oracle_optimum(rig, state, objects, weights, dt)
    got = cc.plan(rig, state, objects, weights, dt, time_limit=120, mip_rel_gap=0.0, fov_margin=0.0)
    assert got.status == "optimal"
    assert want > 0  # the instance is not trivial: something is worth looking at
    assert got.solver_objective == pytest.approx(want, rel=1e-6, abs=1e-6)
