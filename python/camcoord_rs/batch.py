"""Many independent planning problems at once (several sites, Monte-Carlo replicas of one rig):
the models assembled in Rust, the solves on parallel threads."""

from __future__ import annotations

from dataclasses import dataclass

import highspy
import numpy as np

from .candidates import Prepared
from .milp import DEFAULT_FOV_MARGIN
from .planner import Plan, _finish, _prepare, solver_options
from .rig import CameraRig, CameraState
from .solvers import solve_model
from .starts import usable_cores


@dataclass(frozen=True)
class Problem:
    """One independent planning problem for :func:`plan_batch` (arguments as in :func:`plan`)."""

    rig: CameraRig
    state: CameraState
    objects: np.ndarray
    weights: np.ndarray
    dt: float
    camera_positions: np.ndarray | None = None


def plan_batch(
    problems,
    time_limit: float = 10.0,
    workers: int | None = None,
    mip_rel_gap: float = 1e-4,
    backend: str = "rust",
    highs: dict | None = None,
    fov_margin: float = DEFAULT_FOV_MARGIN,
) -> list[Plan]:
    """Plan B independent problems (B rigs, or B Monte-Carlo replicas) at once.

    The models are assembled first (Rust, the GIL released), then solved concurrently by
    ``workers`` threads (default: the cores this process may run on), each HiGHS instance on one thread —
    HiGHS's ``run()`` releases the GIL. Returns the plans in the order of ``problems``.

    HiGHS keeps one global thread scheduler, sized by the first solve; a batch resets it to one
    thread per solve and back afterwards, so do not run other HiGHS solves at the same time.
    The problems start from the greedy plan only, not from the look search of :func:`plan`
    (``reach``), which would spend most of each budget before the solves begin.
    """
    from concurrent.futures import ThreadPoolExecutor

    problems = list(problems)
    for b, prob in enumerate(problems):
        if not isinstance(prob, Problem):
            raise ValueError(f"problems: item {b} is a {type(prob).__name__}, expected a Problem")
    if workers is None:
        workers = usable_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
    # without the look search: it would take most of each problem's budget, one problem after
    # another, before the parallel solves start
    opts = solver_options(time_limit=time_limit, mip_rel_gap=mip_rel_gap, reach=False, highs=highs or {})
    prepared = [
        _prepare(pr.rig, pr.state, pr.objects, pr.weights, pr.dt, opts, backend, pr.camera_positions, fov_margin)
        for pr in problems
    ]

    def solve(prep: Prepared) -> Plan:
        return _finish(
            prep,
            solve_model(prep.model, time_limit, mip_rel_gap, threads=1, options=dict(opts.highs), start=prep.start),
        )

    highspy.Highs.resetGlobalScheduler(True)
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(solve, prepared))
    finally:
        highspy.Highs.resetGlobalScheduler(True)
