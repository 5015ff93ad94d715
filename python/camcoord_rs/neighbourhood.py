"""Large-neighbourhood search for short budgets: HiGHS solves restrictions of the model to the
looks near the best start's camera path, re-centred on every improvement."""

from __future__ import annotations

import time

import numpy as np

from .candidates import Prepared, solver_candidate
from .solvers import SolverResult, solve_model

#: The first neighbourhood keeps the looks whose object lies within this many radians of the
#: start's camera path (both axes) ...
NEIGHBOURHOOD_RADIUS = 0.3
#: ... and a neighbourhood solved without improvement grows by this factor, up to the largest.
NEIGHBOURHOOD_GROWTH = 1.5
NEIGHBOURHOOD_MAX_RADIUS = 1.5


def solve_neighbourhoods(prep: Prepared, deadline: float, mip_rel_gap, threads, options) -> SolverResult:
    """Large-neighbourhood search around the best start, until ``deadline`` (perf_counter).

    The full model is too big for HiGHS to finish its root node within a real-time budget (its
    cut loop alone takes seconds at 20 objects), so it searches a restriction instead: only
    looks near the best plan's camera path stay free (:meth:`MilpModel.restricted`), which its
    presolve shrinks to a model it often solves to optimality in tens of milliseconds. An improved
    plan becomes the next centre; an unimproved, solved neighbourhood grows. Every solution is
    valid for the full model. The bound reported is :meth:`MilpModel.trivial_bound`, since a
    neighbourhood's bound says nothing about the full model.
    """
    t0 = time.perf_counter()
    centre = prep.incumbent
    assert centre is not None, "the neighbourhood search needs a start"
    radius = NEIGHBOURHOOD_RADIUS
    best: SolverResult | None = None  # the answer whose plan earns most so far
    best_value = -np.inf
    opts = dict(options or {})
    opts.setdefault("presolve", "on")
    while True:
        left = deadline - time.perf_counter()
        if left <= 1e-3:
            break
        sub = prep.model.restricted(centre.angles, radius)
        start = sub.solution_from_trajectory(
            centre.angles, centre.rates, centre.accels, prep.weights, prep.rig.fov, prep.fov_margin, prep.look_margin
        )
        res = solve_model(sub, left, mip_rel_gap, threads, options=opts, solver="highs", start=start)
        if res.col_value is None:
            break
        cand = solver_candidate(prep, res.col_value)
        if cand is None:
            break
        if cand.value > best_value:
            best, best_value = res, cand.value
        if cand.value > centre.value * (1.0 + 1e-9):
            centre = cand
        elif res.status == "optimal" and radius < NEIGHBOURHOOD_MAX_RADIUS:
            radius = min(radius * NEIGHBOURHOOD_GROWTH, NEIGHBOURHOOD_MAX_RADIUS)
        else:
            break
    bound = prep.model.trivial_bound(prep.weights)
    elapsed = time.perf_counter() - t0
    if best is None:
        return SolverResult("neighbourhood: no solution", None, np.nan, bound, np.inf, elapsed)
    gap = (bound - best.objective) / bound if bound > 0 else 0.0
    return SolverResult("neighbourhood", best.col_value, best.objective, bound, max(gap, 0.0), elapsed)
