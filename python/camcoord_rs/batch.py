"""Many independent planning problems at once (several sites, Monte-Carlo replicas of one rig,
what-if variants of a scene): every problem gets what :func:`~camcoord_rs.plan` does for it
alone, the look searches of all of them run in one Rust call across the cores, the solves on
parallel threads."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ._validate import nonnegative_scalar
from .milp import DEFAULT_FOV_MARGIN
from .options import SolverOptions
from .planner import FINISH_RESERVE, Plan, _finish, _prepare_starts, _solve_prepared, _with_look_search, solver_options
from .rig import CameraRig, CameraState
from .starts import run_look_searches, usable_cores


@dataclass(frozen=True)
class Problem:
    """One independent planning problem for :func:`plan_batch` (arguments as in :func:`plan`).

    Attributes
    ----------
    rig, state : CameraRig, CameraState
        The m cameras and their current state.
    objects : (n, p, 3) array
        The objects' predicted positions over the p planning steps (step 0 = now).
    weights : (n, p) array
        Weights > 0 of a look at each object at each step.
    dt : float
        Step length Δt.
    camera_positions : (m, p, 3) array, optional
        Camera positions per step for cameras on a known path.
    """

    rig: CameraRig
    state: CameraState
    objects: np.ndarray
    weights: np.ndarray
    dt: float
    camera_positions: np.ndarray | None = None


def plan_batch(
    problems,
    options: SolverOptions | None = None,
    *,
    workers: int | None = None,
    deadline: float | None = None,
    fov_margin: float = DEFAULT_FOV_MARGIN,
    backend: str = "rust",
    **settings,
) -> list[Plan]:
    """Plan B independent problems at once, each as :func:`plan` plans it alone.

    Every problem runs :func:`plan`'s whole pipeline with the same options: its model, the greedy
    plan, the look search, the solver, each within the problem's own budget (``time_limit`` per
    problem, as in :func:`plan`). The problems may differ in size (m, n, p). The look searches of
    all problems run in one Rust call on ``workers`` threads with the GIL released once, one
    search per problem (a single :func:`plan` runs one per core instead); the solves then run on
    ``workers`` threads, one HiGHS thread each. Under a work limit each problem runs the searches
    :func:`plan` runs and its plan is the one :func:`plan` returns for it alone, whatever the
    order of the problems and the number of workers.

    Parameters
    ----------
    problems : iterable of Problem
    options : SolverOptions, optional
        As in :func:`plan`; ``**settings`` are its fields by name (e.g. ``time_limit=0.3``,
        ``work_limit=320``).
    workers : int, optional
        Threads for the searches and the solves (default: the cores this process may run on).
    deadline : float, optional
        Seconds for the whole batch: no search runs past it and the solves get what is left of
        it (a problem reached late gets its greedy insertion and best start); every plan is
        still valid.
    fov_margin, backend
        As in :func:`plan`.

    Returns
    -------
    list of Plan
        In the order of ``problems``.
    """
    began = time.perf_counter()
    problems = list(problems)
    for b, prob in enumerate(problems):
        if not isinstance(prob, Problem):
            raise ValueError(f"problems: item {b} is a {type(prob).__name__}, expected a Problem")
    if workers is None:
        workers = usable_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
    until = np.inf if deadline is None else began + nonnegative_scalar("deadline", deadline)
    opts = solver_options(options, **settings)

    def prepare(b: int):
        pr = problems[b]
        try:
            return _prepare_starts(
                pr.rig,
                pr.state,
                pr.objects,
                pr.weights,
                pr.dt,
                opts,
                backend,
                pr.camera_positions,
                fov_margin,
                searches_alone=False,
            )
        except ValueError as exc:
            raise ValueError(f"problems[{b}]: {exc}") from None

    threads = opts.threads or 1

    def finish(b: int, found) -> Plan:
        prep = _with_look_search(pending[b], found)
        left = min(opts.time_limit - pending[b].spent, until - time.perf_counter()) - FINISH_RESERVE
        return _finish(prep, _solve_prepared(prep, opts, left, threads))

    # the preparations and the solves on the workers too: their Rust parts (the model, the
    # greedy, the geometry) release the GIL
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = list(pool.map(prepare, range(len(problems))))
        searched = [b for b, pe in enumerate(pending) if pe.search is not None]
        found = dict(
            zip(
                searched,
                run_look_searches(
                    [pending[b].search for b in searched], workers, max(until - time.perf_counter(), 0.0)
                ),
            )
        )
        return list(pool.map(lambda b: finish(b, found.get(b)), range(len(problems))))
