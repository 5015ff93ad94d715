"""One planning cycle: :func:`plan` builds the MILP, starts it from the best valid trajectory
known (the greedy plan, the look search, any warm starts), solves it within the budget and
always returns a kinematically valid :class:`Plan` (docs/method.md §10)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validate import backend_name
from .candidates import Prepared, candidate, plan_valuer, solver_candidate
from .kinematics import (
    PLAN_TOLERANCE,
    braking_plan_accels,
    clip_to_bounds,
    hopeless_state_message,
    integrate,
    kinematic_violation,
)
from .milp import DEFAULT_FOV_MARGIN, build_milp
from .neighbourhood import solve_neighbourhoods
from .options import OptionsError, SolverOptions
from .rig import CameraRig, CameraState
from .solvers import SolverResult, solve_model
from .starts import (
    GREEDY_TIME_SHARE,
    GREEDY_TIME_SHARE_WITH_REACH,
    REACH_TIME_SHARE,
    WORK_GREEDY_RESTARTS,
    WORK_SEARCHES,
    greedy_accels,
    look_search_args,
    run_look_searches,
)

#: Seconds of a plan() call's budget kept for turning the solver's answer into a Plan.
FINISH_RESERVE = 0.02

#: Budgets (s) up to which HiGHS's presolve is skipped: it does not check the time limit and
#: takes ~0.4 s on the paper's 20-object model, more than a real-time cycle has.
SHORT_BUDGET = 1.0

#: What ``neighbourhood`` may also be given as in a call (``True``, ``False``, ``None``).
_NEIGHBOURHOOD_WORDS = {True: "on", False: "off", None: "auto"}


def solver_options(options: SolverOptions | None = None, **settings) -> SolverOptions:
    """``options`` (default: :class:`SolverOptions`'s defaults) with ``settings`` applied: any
    field of :class:`SolverOptions` by name, ``solver`` for ``name``, and ``None`` for the
    fields whose 0 means "not set" (``threads``, ``work_limit``, ``look_searches``); for
    ``neighbourhood`` also ``True``/``False``/``None`` for "on"/"off"/"auto"."""
    if options is not None and not isinstance(options, SolverOptions):
        raise ValueError(f"options: expected a SolverOptions, got {type(options).__name__}")
    base = options or SolverOptions()
    if not settings:
        return base
    alias = "solver" in settings
    if alias:
        settings["name"] = settings.pop("solver")
    for key in ("threads", "work_limit", "look_searches"):
        if key in settings and settings[key] is None:
            settings[key] = 0
    if "neighbourhood" in settings and not isinstance(settings["neighbourhood"], str):
        value = settings["neighbourhood"]
        settings["neighbourhood"] = (
            _NEIGHBOURHOOD_WORDS.get(value, value) if isinstance(value, (bool, type(None))) else value
        )
    try:
        return base.replace(**settings)
    except OptionsError as exc:
        # the caller said solver=..., the field is name
        raise OptionsError(f"solver{str(exc)[4:]}" if alias and str(exc).startswith("name:") else str(exc)) from None


@dataclass(frozen=True)
class Plan:
    """A pan/tilt plan for m cameras over p steps (step 0 = the current state).

    Attributes
    ----------
    angles, rates, accels : (m, p, 2) arrays
        Offsets (phi, theta) in rad, rates in rad/time, accelerations in rad/time².
    sees : (m, n, p) bool array
        Camera i has predicted object j inside its field of view at step k (actual geometry
        of the planned angles and the predicted positions, |ε| ≤ ν/2).
    looks : (m, n, p) bool array
        The looks the plan was made for: the MILP's b variables, or for a plan that is a start
        (``source`` ``"warm_start:..."``) the looks its trajectory makes inside the shrunk views
        (the b of the solution it was handed to the solver as); all false for the braking plan.
    objective : float
        Value of the plan in the paper's objective (each object pays its best weight among
        the steps any camera sees it, eq. (40)), recomputed from ``sees``.
    solver_objective, bound, gap : float
        Incumbent value, best bound and relative gap reported by the solver (NaN/inf where
        the solver returned nothing).
    status : str
        ``"optimal"``, ``"time_limit"`` (incumbent at the time limit), ``"neighbourhood"`` (the
        best plan of a large-neighbourhood search, see :func:`plan`), ``"deadline"`` (the last
        improving solution HiGHS reported before the deadline), another HiGHS limit
        (``"iteration_limit"``, ``"solution_limit"``, ``"interrupt"``, ...), or
        ``"fallback:<reason>"`` when the solver returned no usable solution and the best known
        valid trajectory (``source``: a warm start, the greedy plan, or braking) was returned.
    source : str
        ``"solver"``; ``"warm_start:<name>"`` when a given starting trajectory earned more than
        the solver's answer; ``"fallback"`` for the braking plan.
    solve_time : float
        Wall time of the solve in seconds (model hand-over included).
    """

    angles: np.ndarray
    rates: np.ndarray
    accels: np.ndarray
    sees: np.ndarray
    looks: np.ndarray
    objective: float
    solver_objective: float
    bound: float
    gap: float
    status: str
    source: str
    solve_time: float
    dt: float = field(default=0.0)

    @property
    def p(self) -> int:
        return self.angles.shape[1]

    def setpoints(self, t0: float, *, degrees: bool = False, accelerations: bool = False, steps: int | None = None):
        """Time-stamped setpoints of this plan for real heads, camera by camera and step by step,
        step k at ``t0 + k·dt``: :func:`camcoord_rs.heads.setpoints`."""
        from .heads import setpoints

        return setpoints(self, t0, degrees=degrees, accelerations=accelerations, steps=steps)

    def state_at(self, k: int) -> CameraState:
        """Camera state at plan step k (e.g. the next cycle's start after executing k steps)."""
        return CameraState(self.angles[:, k], self.rates[:, k], self.accels[:, k])


def braking_plan(rig: CameraRig, state: CameraState, targets: int, p: int, dt: float, status: str) -> Plan:
    """The braking plan over ``p`` steps as a :class:`Plan` that claims no looks at its ``targets``
    (source ``"fallback"``, objective 0): what a cycle returns when planning itself failed. From a
    state a plan of this package left, it is valid (docs/method.md §10, recursive feasibility).

    Raises
    ------
    ValueError
        When braking leaves the bounds (a state no plan of this package ends in).
    """
    accels = braking_plan_accels(rig, state, p, dt)
    angles, rates = clip_to_bounds(rig, *integrate(state, accels, dt))
    if kinematic_violation(rig, state, angles, rates, accels, dt) > PLAN_TOLERANCE:
        raise ValueError(hopeless_state_message(rig, state, angles, rates))
    none = np.zeros((rig.m, targets, p), dtype=bool)
    return Plan(angles, rates, accels, none, none.copy(), 0.0, np.nan, np.nan, np.inf, status, "fallback", 0.0, dt)


@dataclass
class _Pending:
    """A cycle prepared up to its look search: the model, the valid starts known so far, and the
    look search still to run (``search``: its arguments for :func:`~camcoord_rs.starts.
    run_look_searches`, or None when it does not run)."""

    rig: CameraRig
    state: CameraState
    dt: float
    model: Any
    weights: np.ndarray
    value: Any
    best: Any
    starts: list
    fov_margin: float
    look_margin: Any
    search: tuple | None
    #: seconds of the cycle's budget granted so far: its preparation, and the search's share
    spent: float


def _prepare_starts(
    rig,
    state,
    objects,
    weights,
    dt,
    opts: SolverOptions,
    backend,
    camera_positions,
    fov_margin,
    warm_starts=None,
    look_margin=None,
    reach_start=None,
    searches_alone: bool = True,
) -> _Pending:
    """Everything of a cycle's preparation before its look search. ``searches_alone``: the search
    may use every core (a single :func:`plan`); False: one search, the batch spreads the problems
    over the cores instead (under a work limit the searches are those of a single plan)."""
    backend_name(backend)
    time_limit = opts.time_limit
    work_limit = opts.work_limit or None
    reach_searches = opts.look_searches or None
    started = time.perf_counter()
    model = build_milp(
        rig,
        state,
        objects,
        weights,
        dt,
        backend=backend,
        camera_positions=camera_positions,
        fov_margin=fov_margin,
        tighten=opts.tighten,
        look_margin=look_margin,
    )
    dt = float(dt)
    lay = model.layout
    weights = np.asarray(weights, dtype=np.float64)
    # The braking plan is the last-resort fallback; it can fail near a bound, where a start or
    # the solver may still find a valid plan (_finish raises only when none does).
    value = plan_valuer(weights)
    best = candidate(rig, state, braking_plan_accels(rig, state, lay.p, dt), dt, model, value, "fallback")
    starts = [(f"warm_start:{name}", accels) for name, accels in (warm_starts or {}).items()]
    greedy_share = GREEDY_TIME_SHARE_WITH_REACH if opts.reach else GREEDY_TIME_SHARE
    greedy_work: dict[str, Any] = (
        dict(max_seconds=greedy_share * time_limit) if work_limit is None else dict(restarts=WORK_GREEDY_RESTARTS)
    )
    if opts.greedy and lay.n:
        starts.append(
            (
                "warm_start:greedy",
                greedy_accels(model, rig, state, weights, dt, fov_margin, look_margin, backend=backend, **greedy_work),
            )
        )
    search = None
    spent = time.perf_counter() - started
    if opts.reach and lay.n:
        if work_limit is None:
            # its share counts from the start of the cycle, so a slow model build eats into it
            share = max(REACH_TIME_SHARE * time_limit - spent, 0.0)
            reach_work: dict[str, Any] = dict(max_seconds=share, threads=reach_searches or (0 if searches_alone else 1))
            spent += share
        else:
            reach_work = dict(max_seconds=np.inf, max_rounds=work_limit, threads=reach_searches or WORK_SEARCHES)
        search = look_search_args(
            model, rig, state, weights, dt, fov_margin, look_margin, backend=backend, start=reach_start, **reach_work
        )
    return _Pending(rig, state, dt, model, weights, value, best, starts, fov_margin, look_margin, search, spent)


def _with_look_search(pending: _Pending, found) -> Prepared:
    """The prepared cycle, given what its look search ``found`` (accelerations (m, p, 2), or None):
    the best valid start, and it as a solution of the model for the solver to start from."""
    rig, state, dt, model = pending.rig, pending.state, pending.dt, pending.model
    lay = model.layout
    best = pending.best
    starts = pending.starts + ([("warm_start:reach", found)] if found is not None else [])
    for name, accels in starts:
        accels = np.asarray(accels, dtype=np.float64)
        if accels.shape != (lay.m, lay.p, 2):
            raise ValueError(
                f"warm_starts: {name.removeprefix('warm_start:')!r} must have shape {(lay.m, lay.p, 2)}, "
                f"got {accels.shape}"
            )
        cand = candidate(rig, state, accels, dt, model, pending.value, name)
        if cand is not None and (best is None or cand.value > best.value):
            best = cand
    start = None
    if best is not None and best.value > 0:
        start = model.solution_from_trajectory(
            best.angles, best.rates, best.accels, pending.weights, rig.fov, pending.fov_margin, pending.look_margin
        )
    return Prepared(
        rig, state, pending.value, dt, model, best, start, pending.weights, pending.fov_margin, pending.look_margin
    )


def _prepare(*args, **kwargs) -> Prepared:
    """A single cycle's preparation: its model, starts and look search (:func:`_prepare_starts`)."""
    pending = _prepare_starts(*args, **kwargs)
    found = None if pending.search is None else run_look_searches([pending.search])[0]
    return _with_look_search(pending, found)


#: The solver's plan replaces the best start only when it earns more than this share above it.
TIE_TOLERANCE = 1e-9


def _finish(prep: Prepared, result: SolverResult) -> Plan:
    """The solver's plan when it earns more than the best known valid trajectory, else that one
    (a warm start, else the braking plan; also when the solver has nothing).

    A tie goes to the start: the solver given a start mostly returns its looks, but with its own
    continuous values, a vertex of the LP that puts the cameras on the edges of the shrunk views,
    while the greedy and the look search steer onto their looks' centres as far as the looks
    allow. In closed loop that decides whether prediction errors turn looks into misses
    (``docs/tracking.md``, "Levers": centred looks)."""
    rig, state, dt, lay = prep.rig, prep.state, prep.dt, prep.model.layout
    m, n, p = lay.m, lay.n, lay.p
    inc = prep.incumbent
    reason = result.status
    cand = None
    if result.col_value is not None:
        x = result.col_value
        cand = solver_candidate(prep, x)
        if cand is None:
            reason = "solution_violates_kinematics"
    if cand is None and inc is None:
        # neither braking, nor any start, nor the solver found a valid trajectory
        accels = braking_plan_accels(rig, state, p, dt)
        raise ValueError(hopeless_state_message(rig, state, *integrate(state, accels, dt)))
    if cand is not None and (inc is None or cand.value > inc.value + TIE_TOLERANCE * abs(inc.value)):
        looks = x[lay.b_all] > 0.5
        return Plan(
            cand.angles,
            cand.rates,
            cand.accels,
            cand.sees,
            looks,
            cand.value,
            result.objective,
            result.bound,
            result.gap,
            result.status,
            "solver",
            result.solve_time,
            dt,
        )
    assert inc is not None  # (raised above otherwise)
    # the solver answered but a warm start earns as much or more: keep its status; it had nothing: fallback
    status = result.status if result.col_value is not None and reason == result.status else f"fallback:{reason}"
    looks = np.zeros((m, n, p), dtype=bool)
    if prep.start is not None and inc.source != "fallback":  # prep.start is the incumbent's solution
        looks = prep.start[lay.b_all] > 0.5
    return Plan(
        inc.angles,
        inc.rates,
        inc.accels,
        inc.sees,
        looks,
        inc.value,
        result.objective,
        result.bound,
        result.gap,
        status,
        inc.source,
        result.solve_time,
        dt,
    )


def plan(
    rig: CameraRig,
    state: CameraState,
    objects,
    weights,
    dt,
    options: SolverOptions | None = None,
    *,
    warm_starts: dict | None = None,
    reach_start=None,
    look_margin=None,
    fov_margin: float = DEFAULT_FOV_MARGIN,
    camera_positions=None,
    backend: str = "rust",
    **settings,
) -> Plan:
    """Plan every camera's pan/tilt trajectory for one cycle (docs/method.md §5).

    Parameters
    ----------
    rig, state, objects, weights, dt
        As in :func:`~camcoord_rs.build_milp`: the cameras, their current state, the objects'
        predicted positions (n, p, 3) over the p planning steps (step 0 = now) and the weights
        (n, p) > 0 of a look at each (e.g. :func:`~camcoord_rs.paper_weights`), Δt > 0.
    options : SolverOptions, optional
        How the cycle is solved: its budget, the solver, the starting plans, a work limit.
    **settings
        Fields of :class:`SolverOptions` by name, applied over ``options``, e.g.
        ``time_limit=0.3`` (the wall-time budget of the whole call, preprocessing included; the
        solver gets what is left and its incumbent is returned at the limit), ``work_limit=320``
        (bound the call by look-search rounds instead: the same inputs give the same plan under
        any load; no solver runs, status ``"fallback:skipped: work limit"``), ``solver="glpk"``,
        ``mip_rel_gap``, ``threads``, ``tighten=False`` (the paper's model as written),
        ``greedy``, ``reach``, ``look_searches``, ``neighbourhood`` ("auto": for HiGHS budgets up
        to :data:`SHORT_BUDGET`, where HiGHS does not get past the root node of the whole model,
        search neighbourhoods of the best start instead; status ``"neighbourhood"``), ``highs``
        (further HiGHS options).
    warm_starts : dict of name -> (m, p, 2) array, optional
        Candidate accelerations (e.g. the previous plan shifted by the executed steps). The
        best valid one is handed to the solver as its starting incumbent, and returned instead
        of the solver's plan unless that earns more (``plan.source == "warm_start:<name>"``).
    reach_start : (m, n, p) bool array, optional
        Looks the look search's first search makes before its greedy insertion, where they still
        add something and fit (e.g. the previous plan's ``looks``, shifted by the executed steps).
    look_margin : (m, n, p) or (m, n, p, 2) array, optional
        Per-look margins inside the view (rad), see :func:`~camcoord_rs.build_milp`.
    fov_margin : float
        Inner margin of every planned look (rad), see :func:`~camcoord_rs.build_milp`.
    camera_positions : (m, p, 3) array, optional
        Camera positions per step for cameras on a known path.
    backend : {"rust", "numpy"}
        Preprocessing kernels: Rust, or their NumPy twins (the same plans).

    Returns
    -------
    Plan
        Always kinematically valid (docs/method.md §2 and the bounds to
        :data:`~camcoord_rs.kinematics.PLAN_TOLERANCE`). When the solver finds no solution or
        fails, the best valid start, else the braking plan, with status ``"fallback:<reason>"``.

    Raises
    ------
    ValueError
        For bad arguments, and when no valid plan is found at all — neither braking, nor a start,
        nor the solver (e.g. a rate so close to its bound that the fixed current acceleration
        pushes it out at step 1).
    """
    t0 = time.perf_counter()
    opts = solver_options(options, **settings)
    if warm_starts is not None and not isinstance(warm_starts, dict):
        raise ValueError(
            f"warm_starts: expected a dict of name -> (m, p, 2) accelerations, got {type(warm_starts).__name__}"
        )
    if reach_start is not None and not opts.reach:
        raise ValueError(
            "reach_start: it starts the look search, which reach=False turns off; pass reach=True or no reach_start"
        )
    if reach_start is not None:
        reach_start = np.asarray(reach_start)
        want = (rig.m, *np.shape(objects)[:2])
        if reach_start.dtype != np.bool_ or reach_start.shape != want:
            raise ValueError(
                f"reach_start: expected a bool array of shape {want}, got {reach_start.dtype} {reach_start.shape}"
            )
    prep = _prepare(
        rig,
        state,
        objects,
        weights,
        dt,
        opts,
        backend,
        camera_positions,
        fov_margin,
        warm_starts,
        look_margin,
        reach_start,
    )
    left = opts.time_limit - (time.perf_counter() - t0) - FINISH_RESERVE
    return _finish(prep, _solve_prepared(prep, opts, left, opts.threads or None))


def _solve_prepared(prep: Prepared, opts: SolverOptions, left: float, threads: int | None) -> SolverResult:
    """The solve of a prepared cycle with ``left`` seconds to go: none under a work limit or when
    no time is left, the neighbourhood search for short HiGHS budgets (``neighbourhood``), else
    the whole model from the best start."""
    if opts.work_limit:
        return SolverResult("skipped: work limit", None, np.nan, np.nan, np.inf, 0.0)
    if left <= 1e-3:
        return SolverResult("skipped: no time left after preprocessing", None, np.nan, np.nan, np.inf, 0.0)
    highs_options = dict(opts.highs)
    short = opts.name == "highs" and opts.time_limit <= SHORT_BUDGET
    neighbourhood = short if opts.neighbourhood == "auto" else opts.neighbourhood == "on"
    if neighbourhood and prep.start is not None:  # only HiGHS gets here with neighbourhood on
        return solve_neighbourhoods(prep, time.perf_counter() + left, opts.mip_rel_gap, threads, highs_options)
    if short:
        highs_options.setdefault("presolve", "off")
    return solve_model(
        prep.model, left, opts.mip_rel_gap, threads, options=highs_options, solver=opts.name, start=prep.start
    )
