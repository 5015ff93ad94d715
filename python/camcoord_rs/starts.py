"""Starting plans for every solve: the greedy plan (``rust/src/greedy.rs``) and the look search
on exact reachable sets (``rust/src/reach.rs``), each with its NumPy twin. They change no
optimum; within a short budget they are what the plan is made of."""

from __future__ import annotations

import os
import time

import numpy as np

from . import _core
from ._numpy import greedy as _np_greedy
from ._numpy import reach as _np_reach
from ._validate import backend_name, check_request, positive_int
from .milp import MilpModel, look_half_views
from .rig import CameraRig, CameraState


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, as the Rust searches count them with
    ``available_parallelism``; ``os.cpu_count`` counts the machine's, also under ``taskset``)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # no affinity on this platform (macOS, Windows)
        return os.cpu_count() or 1


#: Randomised greedy passes per cycle beside the deterministic one (~0.02 ms each at 2×20×30) ...
GREEDY_RESTARTS = 5000
#: ... cut short after this fraction of the cycle's time limit. Within a real-time budget HiGHS
#: rarely improves on the start (its root cut loop outlasts 0.3 s), so restarts are the better use
#: of the first part of the budget.
GREEDY_TIME_SHARE = 0.25
#: ... or this one when the reachable-set look search (:func:`reach_accels`) runs too, which
#: makes better use of the budget.
GREEDY_TIME_SHARE_WITH_REACH = 0.02


#: With a work limit (``SolverOptions.work_limit``) instead of a deadline: the look search runs
#: this many independent searches whatever the machine's cores (so the plan does not depend on
#: them) ...
WORK_SEARCHES = 2
#: ... and the greedy this many randomised passes (about what fits into its share of a 0.1 s
#: real-time cycle at 20 objects, ~0.06 ms each).
WORK_GREEDY_RESTARTS = 30


def _look_views(model: MilpModel, rig: CameraRig, fov_margin: float, look_margin, backend: str):
    """What the greedy and the look search plan looks from besides the model's angles: which
    looks are allowed at all (the model's b upper bounds, (m, n, p)) and the half widths of the
    view each must keep its object within ((m, n, p, 2), the model's shrunk views)."""
    backend_name(backend)
    lay = model.layout
    allowed = model.col_upper[lay.b_all] > 0
    return allowed, look_half_views(rig.fov, fov_margin, look_margin, lay.m, lay.n, lay.p)


def greedy_accels(
    model: MilpModel,
    rig: CameraRig,
    state: CameraState,
    weights,
    dt: float,
    fov_margin: float,
    look_margin=None,
    backend: str = "rust",
    wait_penalty: float = 0.1,
    reverse: bool = False,
    restarts: int = GREEDY_RESTARTS,
    alpha: float = 0.3,
    seed: int = 0,
    max_seconds: float = np.inf,
) -> np.ndarray:
    """Accelerations (m, p, 2) of the greedy plan for ``model``'s cycle: camera by camera, steer to
    the reachable look that pays most per step waited, repeat; then brake. The best of one
    deterministic pass and ``restarts`` randomised ones (each pick among the looks within
    ``alpha`` of the best), the restarts cut short after ``max_seconds``. Computed in Rust."""
    allowed, half = _look_views(model, rig, fov_margin, look_margin, backend)
    args = (
        model.angles,
        allowed,
        half,
        np.asarray(weights, dtype=np.float64),
        rig.bounds,
        state.stacked(),
        float(dt),
        float(wait_penalty),
        bool(reverse),
        int(restarts),
        float(alpha),
        int(seed),
        float(max_seconds),
    )
    if backend == "rust":
        return _core.greedy_plan(*args)
    return _np_greedy.greedy_best(*args)


#: Share of the cycle's time limit given to the reachable-set look search (:func:`reach_accels`).
REACH_TIME_SHARE = 0.85
#: ... stopping early after this many rounds in a row without a better look set ...
REACH_MAX_STALE = 2000
#: ... starting afresh after this many rounds without improving the current chain ...
REACH_RESTART_AFTER = 20
#: ... and keeping a round's looks when they earn at least the current ones less this share of the best.
REACH_THRESHOLD = 0.0


def look_search_args(
    model: MilpModel,
    rig: CameraRig,
    state: CameraState,
    weights,
    dt: float,
    fov_margin: float,
    look_margin=None,
    seed: int = 0,
    max_seconds: float = 0.1,
    max_stale: int = REACH_MAX_STALE,
    restart_after: int = REACH_RESTART_AFTER,
    threads: int = 0,
    threshold: float = REACH_THRESHOLD,
    backend: str = "rust",
    max_rounds: int | None = None,
    start=None,
) -> tuple:
    """The arguments of one look search (:func:`reach_accels`), checked, for
    :func:`run_look_searches`: ``(backend, arrays, scalars)``."""
    allowed, half = _look_views(model, rig, fov_margin, look_margin, backend)
    lay = model.layout
    searches = int(threads) or usable_cores()
    # each search keeps a table of every look's interval and its sets: ~64 bytes a look
    check_request(
        "reach_accels",
        f"{lay.m} cameras × {lay.n} targets × {lay.p} steps, {searches} searches",
        64.0 * lay.m * lay.n * lay.p * searches,
    )
    if start is not None:
        start = np.asarray(start)
        if start.shape != allowed.shape or start.dtype != np.bool_:
            raise ValueError(f"start: expected a bool array of shape {allowed.shape}, got {start.dtype} {start.shape}")
    if int(threads) == 0 and backend != "rust":
        threads = usable_cores()
    rounds = _np_reach.NO_ROUND_LIMIT if max_rounds is None else positive_int("max_rounds", max_rounds, minimum=0)
    arrays = (model.angles, allowed, half, np.asarray(weights, dtype=np.float64), rig.bounds, state.stacked(), start)
    scalars = (
        float(dt),
        int(seed),
        float(max_seconds),
        int(max_stale),
        rounds,
        int(restart_after),
        int(threads),
        float(threshold),
    )
    return backend, arrays, scalars


def run_look_searches(searches, workers: int = 1, deadline: float = np.inf) -> list[np.ndarray | None]:
    """The accelerations (m, p, 2) each look search of ``searches`` (:func:`look_search_args`)
    finds, or None where no trajectory stays inside the bounds. Several Rust searches run in one
    call on ``workers`` threads (``_core.reach_plan_batch``: every search of every problem one
    task, the GIL released once), each within its own ``max_seconds`` and all within
    ``deadline`` seconds from the call; NumPy searches run one after the other on the same
    deadline. Under round limits each answer is that of the search run alone."""
    began = time.perf_counter()
    searches = list(searches)
    rust = [i for i, s in enumerate(searches) if s[0] == "rust"]
    found: list = [None] * len(searches)
    # one search alone (a single plan) runs its `threads` searches side by side on the cores;
    # a batch of one would run them one after the other on its single worker
    if len(rust) == 1 and not np.isfinite(deadline):
        _, arrays, scalars = searches[rust[0]]
        found[rust[0]] = _one_search(_core.reach_plan, arrays, scalars)
    elif rust:
        batch = [(searches[i][1], searches[i][2]) for i in rust]
        for i, out in zip(rust, _core.reach_plan_batch(batch, int(workers), float(deadline))):
            found[i] = out
    for i, (backend, arrays, scalars) in enumerate(searches):
        if backend == "rust":
            continue
        left = max(deadline - (time.perf_counter() - began), 0.0)
        found[i] = _one_search(_np_reach.reach_best, arrays, scalars, left)
    return [None if out is None else out[0] for out in found]


def _one_search(search, arrays: tuple, scalars: tuple, left: float = np.inf):
    """``search`` (``_core.reach_plan`` or its twin) on one problem's arguments, its time limit
    at most ``left``."""
    *inputs, start = arrays  # angles, allowed, half, weights, bounds, initial; start looks
    dt, seed, max_seconds, *rest = scalars  # ... then max_stale, max_rounds, restart_after, threads, threshold
    return search(*inputs, dt, seed, min(max_seconds, left), *rest, start)


def reach_accels(*args, **kwargs) -> np.ndarray | None:
    """Accelerations (m, p, 2) of the best set of looks found by a local search that decides
    exactly, on reachable sets, which looks each camera can still add (``reach.rs``): a greedy
    insertion, then rounds of ruin and recreate (remove some looks, insert greedily again, keep
    what earns at least as much), starting afresh after ``restart_after`` rounds without
    improvement, in ``threads`` independent searches (0: one per core), until ``max_seconds``
    have passed, ``max_stale`` rounds in a row found nothing better or each search has run
    ``max_rounds`` rounds. The looks keep objects within the same shrunk views as the model's
    and earn what its objective pays for them. None when no trajectory stays inside the bounds.
    With round limits only (``max_seconds`` inf) the result is reproducible, and the NumPy
    backend returns the same plan. ``start`` ((m, n, p) bool, optional): looks the first search
    makes before its greedy insertion, where they still add something and fit (e.g. the previous
    plan's, shifted by the executed steps); the other searches start afresh. Arguments as
    :func:`look_search_args`."""
    return run_look_searches([look_search_args(*args, **kwargs)])[0]
