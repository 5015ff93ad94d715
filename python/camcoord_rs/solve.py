"""The one place that talks to HiGHS: :func:`plan` solves one cycle's MILP and always returns
a kinematically valid :class:`Plan` (the incumbent on a time limit, the braking plan of
SPEC §5 when the solver has nothing)."""

from __future__ import annotations

import atexit
import os
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

# imported with the package, not on first use: the import takes ~0.15 s, which the first
# plan() call of a process would otherwise spend inside its real-time budget (measured: 310-323 ms
# for a 0.3 s call, 291-295 ms for the next ones; docs/tracking-history.md,
# "Near objects (session 12)")
import highspy
import numpy as np

from . import _core
from ._numpy import greedy as _np_greedy
from ._numpy import reach as _np_reach
from ._validate import backend_name, positive_int, positive_scalar
from .geometry import in_view_of_angles
from .milp import DEFAULT_FOV_MARGIN, MilpModel, best_looks, build_milp, look_costs, look_half_views
from .rig import CameraRig, CameraState

#: Absolute tolerance to which every returned plan meets the kinematics and the bounds.
PLAN_TOLERANCE = 1e-6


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
        best plan of a large-neighbourhood search, see :func:`plan`), another HiGHS limit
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

    def state_at(self, k: int) -> CameraState:
        """Camera state at plan step k (e.g. the next cycle's start after executing k steps)."""
        return CameraState(self.angles[:, k], self.rates[:, k], self.accels[:, k])


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, as the Rust searches count them with
    ``available_parallelism``; ``os.cpu_count`` counts the machine's, also under ``taskset``)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # no affinity on this platform (macOS, Windows)
        return os.cpu_count() or 1


def integrate(state: CameraState, accels: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Angles and rates (m, p, 2) from the current state and accelerations (m, p, 2), SPEC §2."""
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


def _clip_to_bounds(rig: CameraRig, angles: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    inside. With zero initial rates and accelerations this is the "hold still" plan of SPEC §5.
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
    """Largest violation (absolute) of SPEC §2, the fixed step 0 and the rig's bounds."""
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


def _hopeless_state_message(rig: CameraRig, state: CameraState, angles, rates) -> str:
    """Why no plan from ``state`` can stay inside the bounds (the braking plan leaves them)."""
    for name, values, lim in (("rate", rates, rig.rate_limits), ("angle", angles, rig.angle_limits)):
        lo, hi = lim[:, None, :, 0], lim[:, None, :, 1]
        bad = np.argwhere((values < lo - PLAN_TOLERANCE) | (values > hi + PLAN_TOLERANCE))
        if bad.size:
            i, k, a = bad[0]
            return (f"state: no kinematically valid plan exists from this state: the solver found none, and braking "
                    f"as hard as the limits allow, camera {i}'s {name} on axis {('phi', 'theta')[a]} reaches {values[i, k, a]:.6g} at "
                    f"step {k}, outside [{lim[i, a, 0]}, {lim[i, a, 1]}] (initial rate {state.rates[i, a]}, "
                    f"acceleration {state.accels[i, a]})")
    return "state: no kinematically valid plan exists from this state"


def plan_value(sees: np.ndarray, weights: np.ndarray, max_looks: int = 1, look_decay: float = 1.0) -> float:
    """Objective (28) of a plan: each object pays, per (40), its ``max_looks`` best weights among
    the steps at which some camera sees it (paper: once, its best weight); with ``look_decay``
    < 1 its r-th look earns less (:func:`~camcoord_rs.milp.look_costs`)."""
    return _value_of_seen(sees.any(axis=0), weights, look_costs(weights, max_looks, look_decay))


def _value_of_seen(seen: np.ndarray, weights: np.ndarray, costs: np.ndarray) -> float:
    """What ``seen`` (n, p) earns under (40) with ``costs`` (:func:`~camcoord_rs.milp.look_costs`);
    0 without objects."""
    if costs.shape[1] == 1:  # the paper's (40): each object's best seen weight (fast path)
        return float(np.where(seen, weights, 0.0).max(axis=1, initial=0.0).sum())
    return best_looks(np.where(seen, weights, -np.inf), costs)[2]


_STATUS_NAMES = {
    "kOptimal": "optimal",
    "kTimeLimit": "time_limit",
    "kIterationLimit": "iteration_limit",
    "kSolutionLimit": "solution_limit",
    "kInterrupt": "interrupt",
    "kHighsInterrupt": "interrupt",
    "kObjectiveBound": "objective_bound",
    "kObjectiveTarget": "objective_target",
    "kMemoryLimit": "memory_limit",
    "kInfeasible": "infeasible",
    "kUnboundedOrInfeasible": "infeasible_or_unbounded",
    "kUnbounded": "unbounded",
}


@dataclass(frozen=True)
class SolverResult:
    """What HiGHS returned for one model."""

    status: str
    col_value: np.ndarray | None
    objective: float
    bound: float
    gap: float
    solve_time: float


SOLVERS = ("highs", "glpk")


def solve_model(model: MilpModel, time_limit: float = 10.0, mip_rel_gap: float = 1e-4, threads: int | None = None,
                random_seed: int = 0, options: dict | None = None, solver: str = "highs",
                start: np.ndarray | None = None) -> SolverResult:
    """Solve ``model`` with HiGHS (default) or GLPK (the paper's solver, optional extra).

    ``start`` (num_col,) is a feasible solution handed to HiGHS as its first incumbent.
    Solver failures are reported in ``status`` (``"error: ..."``), never raised: the caller
    falls back to a valid plan. Bad options are a ``ValueError``.
    """
    if solver == "highs":
        return _solve_highs(model, time_limit, mip_rel_gap, threads, random_seed, options, start)
    if solver == "glpk":
        if options:
            raise ValueError("options: solver-specific options are only supported for HiGHS")
        return _solve_glpk(model, time_limit, mip_rel_gap)
    raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")


_highs_thread = threading.local()


def _use_highs_threads(threads: int) -> None:
    """HiGHS sets up one task scheduler per calling thread, with the thread count of that thread's
    first solve, and fails every later solve that asks for another count (status kNotset, no
    solution). Reset this thread's scheduler when the count changes (0 = HiGHS's choice), and
    before this module's first solve in a thread, which may follow the caller's own solves."""
    if getattr(_highs_thread, "threads", None) != threads:
        highspy.Highs.resetThreadScheduler(True)
    _highs_thread.threads = threads


#: Seconds past its time limit that a HiGHS solve is waited for before the plan goes on without it.
DEADLINE_GRACE = 0.01
#: Seconds between the main thread's looks at a running solve, so a Ctrl-C takes effect at once.
SIGNAL_POLL = 0.05


class _SolverThread:
    """A long-lived thread that runs HiGHS solves, one at a time. HiGHS sets up a task scheduler
    per calling thread (~7 ms with two threads), so reusing threads saves that on every solve."""

    def __init__(self):
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name="camcoord-highs", daemon=True)
        self._thread.start()

    def _loop(self):
        while (job := self._jobs.get()) is not None:
            job()

    def submit(self, job) -> None:
        self._jobs.put(job)

    def stop(self) -> None:
        """Finish the running solve, if any, and end the thread."""
        self._jobs.put(None)
        self._thread.join()


class _SolverThreads:
    """Idle solver threads, shared by every caller; a solve takes one, or starts one when all are
    busy (a dropped solve keeps its thread until HiGHS returns)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._idle: list[_SolverThread] = []
        self._all: list[_SolverThread] = []

    def take(self) -> _SolverThread:
        with self._lock:
            if self._idle:
                return self._idle.pop()
            worker = _SolverThread()
            self._all.append(worker)
            return worker

    def give_back(self, worker: _SolverThread) -> None:
        with self._lock:
            self._idle.append(worker)

    def stop_all(self) -> None:
        """At exit: let running solves finish rather than tear HiGHS's threads down under them
        (which aborts the process)."""
        with self._lock:
            workers, self._all, self._idle = self._all, [], []
        for worker in workers:
            worker.stop()

    def forget(self) -> None:
        """In a forked child the threads do not exist: start afresh."""
        self._lock = threading.Lock()
        self._idle, self._all = [], []


_solver_threads = _SolverThreads()
atexit.register(_solver_threads.stop_all)
os.register_at_fork(after_in_child=_solver_threads.forget)


def _subscribe(h, channels, callback) -> None:
    """Subscribe ``callback`` to the HiGHS callback ``channels`` (attribute names of ``h``); a
    highspy without such callbacks is left as it is (the caller then does without)."""
    try:
        for name in channels:
            getattr(h, name).subscribe(callback)
    except Exception:  # noqa: BLE001 - older highspy: no callback API
        pass


def _run_by(h, threads: int, deadline: float) -> str | None:
    """Run ``h`` on a solver thread (``h.run`` releases the GIL) and wait for it until ``deadline``
    (``time.perf_counter`` seconds). None when it finished; ``"deadline"`` when it is still
    running then: it is asked to stop through HiGHS's interrupt callbacks (polled where HiGHS
    checks its limits, every 0.1-0.2 s at 40 objects) and its answer is not waited for;
    ``"error: ..."`` when it failed. A KeyboardInterrupt while waiting stops the solve the same
    way, waits for it to return, and propagates: Ctrl-C during a 10 s solve takes effect at
    once instead of leaving the solve to run out its limit (and the interpreter to wait for it
    at exit)."""
    failure: list[BaseException] = []
    done, stop = threading.Event(), threading.Event()
    worker = _solver_threads.take()

    def interrupt(event):
        if stop.is_set():
            event.interrupt()

    # without callbacks a dropped solve runs on until HiGHS looks at its clock
    _subscribe(h, ("cbSimplexInterrupt", "cbIpmInterrupt", "cbMipInterrupt"), interrupt)

    def solve():
        try:
            _use_highs_threads(threads)
            h.run()
        except BaseException as exc:  # noqa: BLE001 - reported to the caller
            failure.append(exc)
        finally:
            done.set()
            _solver_threads.give_back(worker)

    worker.submit(solve)
    try:
        finished = done.is_set()
        # Short waits, not one long one: the kernel may hand a Ctrl-C to any thread (a solver or
        # timer thread), and Python then raises it only when the main thread runs again.
        while not finished and (left := deadline - time.perf_counter()) > 0:
            finished = done.wait(min(left, SIGNAL_POLL))
    except KeyboardInterrupt:
        stop.set()
        done.wait()
        raise
    if not finished:
        stop.set()
        return "deadline"
    return f"error: {failure[0]}" if failure else None


def _solve_highs(model, time_limit, mip_rel_gap, threads, random_seed, options, start=None) -> SolverResult:
    t0 = time.perf_counter()
    try:
        h = model.to_highs()
        if start is not None:
            h.setSolution(model.num_col, np.arange(model.num_col, dtype=np.int32), np.asarray(start, dtype=np.float64))
        h.setOptionValue("time_limit", float(time_limit))
        h.setOptionValue("mip_rel_gap", float(mip_rel_gap))
        h.setOptionValue("random_seed", int(random_seed))
        if threads:
            h.setOptionValue("threads", int(threads))
        for key, value in (options or {}).items():
            if h.setOptionValue(key, value) == highspy.HighsStatus.kError:
                raise ValueError(f"options: HiGHS rejected option {key!r} = {value!r}")
        count = int((options or {}).get("threads", threads or 0))
    except ValueError:
        raise
    except Exception as exc:  # the solver failing is reported, never raised: the caller gets a fallback
        return SolverResult(f"error: {exc}", None, np.nan, np.nan, np.inf, time.perf_counter() - t0)
    # HiGHS checks its clock only between long steps (its root LP takes 0.1-0.3 s at 40 objects),
    # so it may answer long after its time limit; the plan does not wait for it, but keeps the
    # last improving solution HiGHS reported on the way.
    latest: list = []

    def improved(event):
        out = event.data_out
        latest[:] = [(float(out.objective_function_value), np.array(out.mip_solution, dtype=np.float64),
                      float(out.mip_dual_bound))]

    _subscribe(h, ("cbMipImprovingSolution",), improved)  # without callbacks a dropped solve returns nothing
    failed = _run_by(h, count, t0 + float(time_limit) + DEADLINE_GRACE)
    if failed == "deadline" and latest:
        objective, x, bound = latest[0]
        gap = abs(bound - objective) / max(abs(objective), 1.0) if np.isfinite(bound) else np.inf
        return SolverResult("deadline", x, objective, bound, gap, time.perf_counter() - t0)
    if failed:
        return SolverResult(failed, None, np.nan, np.nan, np.inf, time.perf_counter() - t0)
    ms = h.getModelStatus()
    name = _STATUS_NAMES.get(ms.name if hasattr(ms, "name") else str(ms), str(ms).split(".")[-1])
    info = h.getInfo()
    has_solution = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
    col_value = np.asarray(h.getSolution().col_value, dtype=np.float64) if has_solution else None
    objective = float(info.objective_function_value) if has_solution else np.nan
    bound = float(info.mip_dual_bound)
    gap = float(info.mip_gap) if has_solution else np.inf
    return SolverResult(name, col_value, objective, bound, gap, time.perf_counter() - t0)


def _solve_glpk(model, time_limit, mip_rel_gap) -> SolverResult:
    """GLPK through swiglpk, as the paper ran it: branch and bound under a time limit.

    The model reaches GLPK as MPS (the same model HiGHS gets, as a minimisation). GLPK does
    not expose its branch-and-bound bound without a C callback, so ``bound`` is the root LP
    relaxation's value: valid, but weaker than HiGHS's.
    """
    import tempfile

    try:
        import swiglpk as glpk
    except ImportError:
        raise ValueError('solver: "glpk" needs the optional extra: pip install "camcoord_rs[glpk]"') from None
    t0 = time.perf_counter()
    glpk.glp_term_out(glpk.GLP_OFF)
    lp = glpk.glp_create_prob()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = model.write_mps(Path(tmp) / "model.mps", minimize=True)
            if glpk.glp_read_mps(lp, glpk.GLP_MPS_FILE, None, str(path)) != 0:
                return SolverResult("error: GLPK could not read the model", None, np.nan, np.nan, np.inf,
                                    time.perf_counter() - t0)
        smcp = glpk.glp_smcp()
        glpk.glp_init_smcp(smcp)
        smcp.msg_lev = glpk.GLP_MSG_OFF
        smcp.tm_lim = max(1, int(1000 * time_limit))
        glpk.glp_simplex(lp, smcp)
        if glpk.glp_get_status(lp) != glpk.GLP_OPT:
            return SolverResult("error: GLPK's LP relaxation did not solve", None, np.nan, np.nan, np.inf,
                                time.perf_counter() - t0)
        bound = -glpk.glp_get_obj_val(lp)
        iocp = glpk.glp_iocp()
        glpk.glp_init_iocp(iocp)
        iocp.msg_lev = glpk.GLP_MSG_OFF
        iocp.mip_gap = float(mip_rel_gap)
        iocp.tm_lim = max(1, int(1000 * (time_limit - (time.perf_counter() - t0))))
        ret = glpk.glp_intopt(lp, iocp)
        mip = glpk.glp_mip_status(lp)
        if mip not in (glpk.GLP_OPT, glpk.GLP_FEAS):
            status = "time_limit" if ret == glpk.GLP_ETMLIM else f"error: GLPK intopt returned {ret}"
            return SolverResult(status, None, np.nan, bound, np.inf, time.perf_counter() - t0)
        col_value = np.array([glpk.glp_mip_col_val(lp, j) for j in range(1, model.num_col + 1)])
        objective = -glpk.glp_mip_obj_val(lp)
        if mip == glpk.GLP_OPT:
            status, bound = "optimal", objective
        else:
            status = "time_limit" if ret == glpk.GLP_ETMLIM else "interrupt"
        gap = (bound - objective) / max(abs(objective), 1e-10) if status != "optimal" else 0.0
        return SolverResult(status, col_value, objective, bound, gap, time.perf_counter() - t0)
    finally:
        glpk.glp_delete_prob(lp)


@dataclass(frozen=True)
class _Candidate:
    """A kinematically valid trajectory and what it earns in the paper objective."""

    angles: np.ndarray
    rates: np.ndarray
    accels: np.ndarray
    sees: np.ndarray
    value: float
    source: str


@dataclass(frozen=True)
class _Prepared:
    """A cycle's model, its best known valid trajectory and the start handed to the solver."""

    rig: CameraRig
    state: CameraState
    value: object  # sees -> objective
    dt: float
    model: MilpModel
    incumbent: _Candidate | None  # None: no valid trajectory known before solving
    start: np.ndarray | None
    # what solution_from_trajectory needs to turn a trajectory into a start for a restricted model
    weights: np.ndarray
    fov_margin: float
    look_margin: np.ndarray | None


def _plan_valuer(weights: np.ndarray, model: MilpModel):
    """sees (m, n, p) -> :func:`plan_value` with these weights and the model's (40)."""
    costs = model.look_costs
    return lambda sees: _value_of_seen(sees.any(axis=0), weights, costs)


def _candidate(rig, state, accels, dt, model, value, source) -> _Candidate | None:
    """The trajectory of ``accels`` (step 0 set to the state's), or None if it is not valid.
    What it sees is judged on the local angles ``model`` was built from (no second transform)."""
    accels = np.clip(np.array(accels, dtype=np.float64), rig.accel_limits[:, None, :, 0],
                     rig.accel_limits[:, None, :, 1])
    accels[:, 0] = state.accels
    angles, rates = _clip_to_bounds(rig, *integrate(state, accels, dt))
    if kinematic_violation(rig, state, angles, rates, accels, dt) > PLAN_TOLERANCE:
        return None
    sees = in_view_of_angles(rig, model.angles, model.viewable, angles)
    return _Candidate(angles, rates, accels, sees, value(sees), source)


#: Randomised greedy passes per cycle beside the deterministic one (~0.02 ms each at 2×20×30) ...
GREEDY_RESTARTS = 5000
#: ... cut short after this fraction of the cycle's time limit. Within a real-time budget HiGHS
#: rarely improves on the start (its root cut loop outlasts 0.3 s), so restarts are the better use
#: of the first part of the budget (2×20×30, 0.3 s: 100 restarts earn 0.80 of the 10 s paper-model
#: result, 5000 restarts 0.86; docs/tracking.md, "Single planning cycles").
GREEDY_TIME_SHARE = 0.25
#: ... or this one when the reachable-set look search (:func:`reach_accels`) runs too, which
#: makes better use of the budget (docs/tracking-history.md, "The look search on reachable sets
#: (session 10)").
GREEDY_TIME_SHARE_WITH_REACH = 0.02


#: With a work limit (:func:`plan`'s ``work_limit``) instead of a deadline: the look search runs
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


def greedy_accels(model: MilpModel, rig: CameraRig, state: CameraState, weights, dt: float, fov_margin: float,
                  look_margin=None, max_looks: int | None = None, backend: str = "rust", wait_penalty: float = 0.1,
                  reverse: bool = False, restarts: int = GREEDY_RESTARTS, alpha: float = 0.3,
                  seed: int = 0, max_seconds: float = np.inf) -> np.ndarray:
    """Accelerations (m, p, 2) of the greedy plan for ``model``'s cycle: camera by camera, steer to
    the reachable look that pays most per step waited, repeat; then brake. The best of one
    deterministic pass and ``restarts`` randomised ones (each pick among the looks within
    ``alpha`` of the best), the restarts cut short after ``max_seconds``. Computed in Rust.
    ``max_looks`` (looks each object pays) defaults to the model's."""
    if max_looks is None:
        max_looks = model.max_looks
    allowed, half = _look_views(model, rig, fov_margin, look_margin, backend)
    args = (model.angles, allowed, half, np.asarray(weights, dtype=np.float64), int(max_looks), rig.bounds,
            state.stacked(), float(dt), float(wait_penalty), bool(reverse), int(restarts), float(alpha), int(seed),
            float(max_seconds))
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


def reach_accels(model: MilpModel, rig: CameraRig, state: CameraState, weights, dt: float, fov_margin: float,
                 look_margin=None, seed: int = 0, max_seconds: float = 0.1, max_stale: int = REACH_MAX_STALE,
                 restart_after: int = REACH_RESTART_AFTER, threads: int = 0, threshold: float = REACH_THRESHOLD,
                 backend: str = "rust", max_rounds: int | None = None, start=None) -> np.ndarray | None:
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
    plan's, shifted by the executed steps); the other searches start afresh."""
    allowed, half = _look_views(model, rig, fov_margin, look_margin, backend)
    if start is not None:
        start = np.asarray(start)
        if start.shape != allowed.shape or start.dtype != np.bool_:
            raise ValueError(f"start: expected a bool array of shape {allowed.shape}, got {start.dtype} {start.shape}")
    if int(threads) == 0 and backend != "rust":
        threads = usable_cores()
    rounds = _np_reach.NO_ROUND_LIMIT if max_rounds is None else positive_int("max_rounds", max_rounds, minimum=0)
    args = (model.angles, allowed, half, np.asarray(weights, dtype=np.float64), model.look_costs, rig.bounds,
            state.stacked(), float(dt), int(seed), float(max_seconds), int(max_stale), rounds, int(restart_after),
            int(threads), float(threshold), start)
    out = _core.reach_plan(*args) if backend == "rust" else _np_reach.reach_best(*args)
    return None if out is None else out[0]


def _prepare(rig, state, objects, weights, dt, time_limit, mip_rel_gap, solver, backend, camera_positions,
             fov_margin, tighten=True, warm_starts=None, look_margin=None, max_looks=1, greedy=True,
             pair_gap=None, look_decay=1.0, reach=True, work_limit=None, reach_start=None,
             reach_searches=None) -> _Prepared:
    backend_name(backend)
    positive_scalar("time_limit", time_limit)
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    if not 0 <= float(mip_rel_gap) < 1:
        raise ValueError(f"mip_rel_gap: must lie in [0, 1), got {mip_rel_gap}")
    started = time.perf_counter()
    model = build_milp(rig, state, objects, weights, dt, backend=backend, camera_positions=camera_positions,
                       fov_margin=fov_margin, tighten=tighten, look_margin=look_margin, max_looks=max_looks,
                       pair_gap=pair_gap, look_decay=look_decay)
    dt = float(dt)
    lay = model.layout
    weights = np.asarray(weights, dtype=np.float64)
    # The braking plan is the last-resort fallback; it can fail near a bound, where a start or
    # the solver may still find a valid plan (_finish raises only when none does).
    value = _plan_valuer(weights, model)
    best = _candidate(rig, state, braking_plan_accels(rig, state, lay.p, dt), dt, model, value, "fallback")
    starts = [(f"warm_start:{name}", accels) for name, accels in (warm_starts or {}).items()]
    greedy_share = GREEDY_TIME_SHARE_WITH_REACH if reach else GREEDY_TIME_SHARE
    if work_limit is None:
        greedy_work = dict(max_seconds=greedy_share * time_limit)
    else:
        greedy_work = dict(restarts=WORK_GREEDY_RESTARTS)
    if greedy and lay.n:
        starts.append(("warm_start:greedy", greedy_accels(model, rig, state, weights, dt, fov_margin, look_margin,
                                                          backend=backend, **greedy_work)))
    if reach and lay.n:
        if work_limit is None:
            # its share counts from the start of the call, so a slow model build eats into it
            reach_work = dict(max_seconds=max(REACH_TIME_SHARE * time_limit - (time.perf_counter() - started), 0.0),
                              threads=reach_searches or 0)
        else:
            reach_work = dict(max_seconds=np.inf, max_rounds=work_limit, threads=reach_searches or WORK_SEARCHES)
        accels = reach_accels(model, rig, state, weights, dt, fov_margin, look_margin, backend=backend,
                              start=reach_start, **reach_work)
        if accels is not None:
            starts.append(("warm_start:reach", accels))
    for name, accels in starts:
        accels = np.asarray(accels, dtype=np.float64)
        if accels.shape != (lay.m, lay.p, 2):
            raise ValueError(f"warm_starts: {name.removeprefix('warm_start:')!r} must have shape {(lay.m, lay.p, 2)}, "
                             f"got {accels.shape}")
        cand = _candidate(rig, state, accels, dt, model, value, name)
        if cand is not None and (best is None or cand.value > best.value):
            best = cand
    start = None
    if best is not None and best.value > 0:
        start = model.solution_from_trajectory(best.angles, best.rates, best.accels, weights, rig.fov, fov_margin,
                                               look_margin)
    return _Prepared(rig, state, value, dt, model, best, start, weights, fov_margin, look_margin)


def _solver_candidate(prep: _Prepared, x: np.ndarray) -> _Candidate | None:
    """The trajectory of a solver's column vector, re-integrated from its accelerations (clipped
    into their bounds): the dynamics then hold to rounding, not to the solver's tolerance."""
    lay = prep.model.layout
    i, a, k = np.ix_(np.arange(lay.m), np.arange(2), np.arange(lay.p))
    accels = np.transpose(x[lay.cont(i, a, 2, k)], (0, 2, 1))
    return _candidate(prep.rig, prep.state, accels, prep.dt, prep.model, prep.value, "solver")


#: The solver's plan replaces the best start only when it earns more than this share above it.
TIE_TOLERANCE = 1e-9


def _finish(prep: _Prepared, result: SolverResult) -> Plan:
    """The solver's plan when it earns more than the best known valid trajectory, else that one
    (a warm start, else the braking plan; also when the solver has nothing).

    A tie goes to the start: the solver given a start mostly returns its looks, but with its own
    continuous values, a vertex of the LP that puts the cameras on the edges of the shrunk views,
    while the greedy and the look search steer onto their looks' centres as far as the looks
    allow. In closed loop that decides whether prediction errors turn looks into misses (20
    objects, 8 seeds: object-steps tracked 87.4 % → 91.6 % on average; docs/tracking-history.md,
    "Looks on the edge (session 11)")."""
    rig, state, dt, lay = prep.rig, prep.state, prep.dt, prep.model.layout
    m, n, p = lay.m, lay.n, lay.p
    inc = prep.incumbent
    reason = result.status
    cand = None
    if result.col_value is not None:
        x = result.col_value
        cand = _solver_candidate(prep, x)
        if cand is None:
            reason = "solution_violates_kinematics"
    if cand is None and inc is None:
        # neither braking, nor any start, nor the solver found a valid trajectory
        accels = braking_plan_accels(rig, state, p, dt)
        raise ValueError(_hopeless_state_message(rig, state, *integrate(state, accels, dt)))
    if cand is not None and (inc is None or cand.value > inc.value + TIE_TOLERANCE * abs(inc.value)):
        looks = x[lay.b_all] > 0.5
        return Plan(cand.angles, cand.rates, cand.accels, cand.sees, looks, cand.value, result.objective,
                    result.bound, result.gap, result.status, "solver", result.solve_time, dt)
    # the solver answered but a warm start earns as much or more: keep its status; it had nothing: fallback
    status = result.status if result.col_value is not None and reason == result.status else f"fallback:{reason}"
    looks = np.zeros((m, n, p), dtype=bool)
    if prep.start is not None and inc.source != "fallback":  # prep.start is the incumbent's solution
        looks = prep.start[lay.b_all] > 0.5
    return Plan(inc.angles, inc.rates, inc.accels, inc.sees, looks, inc.value,
                result.objective, result.bound, result.gap, status, inc.source, result.solve_time, dt)


#: Seconds of a plan() call's budget kept for turning the solver's answer into a Plan.
FINISH_RESERVE = 0.02

#: Budgets (s) up to which HiGHS's presolve is skipped: it does not check the time limit and
#: takes ~0.4 s on the paper's 20-object model, more than a real-time cycle has.
SHORT_BUDGET = 1.0


#: Large-neighbourhood search (budgets up to SHORT_BUDGET): the first neighbourhood keeps the
#: looks whose object lies within this many radians of the start's camera path (both axes) ...
NEIGHBOURHOOD_RADIUS = 0.3
#: ... and a neighbourhood solved without improvement grows by this factor, up to the largest.
NEIGHBOURHOOD_GROWTH = 1.5
NEIGHBOURHOOD_MAX_RADIUS = 1.5


def _solve_neighbourhoods(prep: _Prepared, deadline: float, mip_rel_gap, threads, options) -> SolverResult:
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
        start = sub.solution_from_trajectory(centre.angles, centre.rates, centre.accels, prep.weights, prep.rig.fov,
                                             prep.fov_margin, prep.look_margin)
        res = solve_model(sub, left, mip_rel_gap, threads, options=opts, solver="highs", start=start)
        if res.col_value is None:
            break
        cand = _solver_candidate(prep, res.col_value)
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


def plan(
    rig: CameraRig,
    state: CameraState,
    objects,
    weights,
    dt,
    time_limit: float = 10.0,
    mip_rel_gap: float = 1e-4,
    threads: int | None = None,
    backend: str = "rust",
    camera_positions=None,
    solver_options: dict | None = None,
    fov_margin: float = DEFAULT_FOV_MARGIN,
    solver: str = "highs",
    tighten: bool = True,
    warm_starts: dict | None = None,
    look_margin=None,
    max_looks: int = 1,
    greedy: bool = True,
    neighbourhood: bool | None = None,
    pair_gap: int | None = None,
    look_decay: float = 1.0,
    reach: bool = True,
    work_limit: int | None = None,
    reach_start=None,
    reach_searches: int | None = None,
) -> Plan:
    """Plan every camera's pan/tilt trajectory for one cycle (SPEC §5).

    Parameters
    ----------
    rig, state, objects, weights, dt, backend, camera_positions
        As in :func:`build_milp`: objects (n, p, 3) predicted positions, weights (n, p) > 0.
    time_limit : float
        Wall-time budget of the whole call in seconds (paper: 10), preprocessing included: the
        solver gets what is left, and its incumbent is returned at the limit. Budgets up to
        :data:`SHORT_BUDGET` skip HiGHS's presolve on the whole model, which does not watch the
        clock (see ``neighbourhood``).
    mip_rel_gap : float
        Relative optimality gap at which the solver stops.
    threads : int, optional
        HiGHS threads (default: HiGHS's choice).
    solver_options : dict, optional
        Further HiGHS options by name.
    fov_margin : float
        Inner margin of planned looks (rad), see :func:`build_milp`.
    solver : {"highs", "glpk"}
        GLPK (the paper's solver) needs the optional ``glpk`` extra.
    tighten : bool
        The stronger model with the same optimum (see :func:`build_milp`); ``False`` solves the
        paper's model exactly as written.
    warm_starts : dict of name -> (m, p, 2) array, optional
        Candidate accelerations (e.g. the previous plan shifted by the executed steps). The
        best valid one is handed to the solver as its starting incumbent, and returned instead
        of the solver's plan unless that earns more (``plan.source == "warm_start:<name>"``; a
        tie keeps the start's own trajectory, see :data:`TIE_TOLERANCE`).
    look_margin, max_looks, look_decay
        Per-look margins inside the view, looks paid per object per cycle, and how much less
        each further look earns (see :func:`build_milp`); ``plan.objective`` then counts them
        the same way.
    greedy : bool
        Also start from the fast greedy plan (:func:`greedy_accels`); changes no optimum.
    reach : bool
        Also start from the best look set the reachable-set search (:func:`reach_accels`) finds
        in :data:`REACH_TIME_SHARE` of the budget (it stops earlier once it stops improving);
        changes no optimum.
    reach_start : (m, n, p) bool array, optional
        Looks the look search's first search makes before its greedy insertion, where they
        still add something and fit (e.g. the previous plan's ``looks``, shifted by the executed
        steps: the search goes on from the last cycle's work); the other searches start afresh.
        Changes no optimum.
    reach_searches : int, optional
        Independent searches the look search runs side by side, each on a thread, the best
        kept. Default: one per core the process may run on (:func:`usable_cores`), or
        :data:`WORK_SEARCHES` with a ``work_limit``. One search on a 2-core machine tracks as
        well in the closed loop and its cycles keep their deadline more often (docs/tracking-history.md,
        session 33).
    neighbourhood : bool, optional
        Search neighbourhoods of the best start (:func:`_solve_neighbourhoods`: HiGHS solves
        restrictions of the model to the looks near the start's camera path, re-centred on every
        improvement, presolve on) instead of the whole model. Default: on for HiGHS budgets up to
        :data:`SHORT_BUDGET`, where HiGHS does not get past the root node of the whole model.
        Such plans have status ``"neighbourhood"`` and, as ``bound``, the trivial bound of
        :meth:`MilpModel.trivial_bound` (every object paid its best weights). HiGHS only:
        ``neighbourhood=True`` with ``solver="glpk"`` is refused.
    pair_gap : int, optional
        Add the valid inequalities excluding pairs of looks one camera cannot both make, for
        looks at most this many steps apart (see :func:`build_milp`); changes no optimum.
    work_limit : int, optional
        Bound the call by work instead of wall time: the look search (``reach``) runs this many
        rounds in each of ``reach_searches`` (:data:`WORK_SEARCHES`) searches, the greedy
        :data:`WORK_GREEDY_RESTARTS` randomised passes, and no solver runs (``time_limit`` is
        not used; status ``"fallback:skipped: work limit"``). The same inputs then give the
        same plan under any load (and on another machine with the same NumPy and HiGHS), which
        is what studies comparing planners need. Within a 0.1 s real-time cycle the solver
        hardly ever gets time after the search anyway (docs/tracking-history.md, "A loop bounded by
        work ... (session 20)"); how many rounds take that long at 20 objects on 2 cores depends on
        the machine and its load: 45–85 a search in sessions 20–27, a median 330 in one search in
        session 40 (docs/tracking-history.md, "The capacity study with the tour ... (session 40)"),
        530–614 with session 41's faster search ("A faster look search, and more search that does
        not pay (session 41)").

    Returns
    -------
    Plan
        Always kinematically valid (SPEC §2 and the bounds to :data:`PLAN_TOLERANCE`). When the
        solver finds no solution or fails, the braking plan with status ``"fallback:<reason>"``.

    Raises
    ------
    ValueError
        For bad arguments, and when no valid plan is found at all — neither braking, nor a start,
        nor the solver (e.g. a rate so close to its bound that the fixed current acceleration
        pushes it out at step 1).
    """
    t0 = time.perf_counter()
    if neighbourhood and solver != "highs":
        raise ValueError(f"neighbourhood: the neighbourhood search needs solver='highs', got solver={solver!r}")
    if reach_start is not None and not reach:
        raise ValueError("reach_start: it starts the look search, which reach=False turns off; pass reach=True or "
                         "no reach_start")
    if reach_searches is not None:
        reach_searches = positive_int("reach_searches", reach_searches)
    if work_limit is not None:
        work_limit = positive_int("work_limit", work_limit, minimum=0)
        if neighbourhood:
            raise ValueError("neighbourhood: a work limit runs no solver, so no neighbourhood search either; "
                             "pass work_limit=None or neighbourhood=None")
    prep = _prepare(rig, state, objects, weights, dt, time_limit, mip_rel_gap, solver, backend, camera_positions,
                    fov_margin, tighten, warm_starts, look_margin, max_looks, greedy, pair_gap, look_decay, reach,
                    work_limit, reach_start, reach_searches)
    left = time_limit - (time.perf_counter() - t0) - FINISH_RESERVE
    if work_limit is not None:
        result = SolverResult("skipped: work limit", None, np.nan, np.nan, np.inf, 0.0)
    elif left <= 1e-3:
        result = SolverResult("skipped: no time left after preprocessing", None, np.nan, np.nan, np.inf, 0.0)
    else:
        options = dict(solver_options or {})
        short = solver == "highs" and time_limit <= SHORT_BUDGET
        if neighbourhood is None:
            neighbourhood = short
        if neighbourhood and prep.start is not None:  # only HiGHS gets here with neighbourhood on
            result = _solve_neighbourhoods(prep, t0 + time_limit - FINISH_RESERVE, mip_rel_gap, threads, options)
        else:
            if short:
                options.setdefault("presolve", "off")
            result = solve_model(prep.model, left, mip_rel_gap, threads, options=options, solver=solver,
                                 start=prep.start)
    return _finish(prep, result)


@dataclass(frozen=True)
class Problem:
    """One independent planning problem for :func:`plan_batch` (arguments as in :func:`plan`)."""

    rig: CameraRig
    state: CameraState
    objects: np.ndarray
    weights: np.ndarray
    dt: float
    camera_positions: np.ndarray | None = None


def plan_batch(problems, time_limit: float = 10.0, workers: int | None = None, mip_rel_gap: float = 1e-4,
               backend: str = "rust", solver_options: dict | None = None,
               fov_margin: float = DEFAULT_FOV_MARGIN) -> list[Plan]:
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
    prepared = [_prepare(pr.rig, pr.state, pr.objects, pr.weights, pr.dt, time_limit, mip_rel_gap, "highs", backend,
                         pr.camera_positions, fov_margin, reach=False) for pr in problems]

    def solve(prep):
        return _finish(prep, solve_model(prep.model, time_limit, mip_rel_gap, threads=1, options=solver_options,
                                         start=prep.start))

    highspy.Highs.resetGlobalScheduler(True)
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(solve, prepared))
    finally:
        highspy.Highs.resetGlobalScheduler(True)
