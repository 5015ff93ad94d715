"""The MILP solvers: HiGHS (each solve on a worker thread, not waited for past its deadline,
stopped through its interrupt callbacks) and GLPK, the paper's. :func:`solve_model` never
raises on a solver failure: it reports it in the status, and the caller falls back to a valid
plan."""

from __future__ import annotations

import atexit
import os
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

# imported with the package, not on first use: the import takes ~0.15 s, which the first
# plan() call of a process would otherwise spend inside its real-time budget
import highspy
import numpy as np

from .milp import MilpModel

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
    "kSolveError": "solve_error",
    "kModelError": "model_error",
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


def solve_model(
    model: MilpModel,
    time_limit: float = 10.0,
    mip_rel_gap: float = 1e-4,
    threads: int | None = None,
    random_seed: int = 0,
    options: dict | None = None,
    solver: str = "highs",
    start: np.ndarray | None = None,
) -> SolverResult:
    """Solve ``model`` with HiGHS (default) or GLPK (the paper's solver, optional extra).

    ``start`` (num_col,) is a feasible solution handed to HiGHS as its first incumbent.
    Solver failures are reported in ``status`` (``"error: ..."``), never raised: the caller
    falls back to a valid plan. Bad options are a ``ValueError``.
    """
    if solver == "highs":
        return _solve_highs(model, time_limit, mip_rel_gap, threads, random_seed, options, start)
    if solver == "glpk":
        if options:
            raise ValueError("highs: solver-specific options are only supported for HiGHS")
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
#: Seconds the interpreter waits at exit for running solves to return.
EXIT_WAIT = 15.0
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

    def stop(self, timeout: float | None = None) -> None:
        """Finish the running solve, if any, and end the thread (waiting at most ``timeout``)."""
        self._jobs.put(None)
        self._thread.join(timeout)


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
            if worker in self._all:  # not one stop_all has told to end
                self._idle.append(worker)

    def stop_all(self, timeout: float = EXIT_WAIT) -> None:
        """At exit: let running solves finish rather than tear HiGHS's threads down under them
        (which aborts the process), but wait at most ``timeout`` seconds in all: a solve that
        never returns must not keep the interpreter from exiting (its threads are daemons)."""
        with self._lock:
            workers, self._all, self._idle = self._all, [], []
        until = time.perf_counter() + timeout
        for worker in workers:
            worker.stop(max(until - time.perf_counter(), 0.0))

    def forget(self) -> None:
        """In a forked child the threads do not exist: start afresh."""
        self._lock = threading.Lock()
        self._idle, self._all = [], []


_solver_threads = _SolverThreads()
atexit.register(_solver_threads.stop_all)
os.register_at_fork(after_in_child=_solver_threads.forget)


def _subscribe(h, channels, callback, faults: list) -> None:
    """Subscribe ``callback`` to the HiGHS callback ``channels`` (attribute names of ``h``); a
    highspy without such callbacks is left as it is (the caller then does without). An exception
    inside the callback does not reach HiGHS (which would end the solve with a bare error): it is
    kept in ``faults`` and the solve asked to stop, and the caller names it in the status."""

    def guarded(event):
        try:
            callback(event)
        except BaseException as exc:  # noqa: BLE001 - reported through the solve's status
            faults.append(exc)
            try:
                event.interrupt()
            except Exception:  # noqa: BLE001 - a channel that cannot interrupt: the solve goes on
                pass

    try:
        for name in channels:
            getattr(h, name).subscribe(guarded)
    except Exception:  # noqa: BLE001 - older highspy: no callback API
        pass


def _run_by(h, threads: int, deadline: float, faults: list) -> str | None:
    """Run ``h`` on a solver thread (``h.run`` releases the GIL) and wait for it until ``deadline``
    (``time.perf_counter`` seconds). None when it finished; ``"deadline"`` when it is still
    running then: it is asked to stop through HiGHS's interrupt callbacks (polled where HiGHS
    checks its limits, every 0.1-0.2 s at 40 objects) and its answer is not waited for;
    ``"error: ..."`` when it failed. A KeyboardInterrupt while waiting stops the solve the same
    way, waits for it to return, and propagates: Ctrl-C during a 10 s solve takes effect at
    once instead of leaving the solve to run out its limit (and the interpreter to wait for it
    at exit). ``faults`` collects exceptions raised inside the callbacks (:func:`_subscribe`)."""
    failure: list[BaseException] = []
    returned: list = []
    done, stop = threading.Event(), threading.Event()
    worker = _solver_threads.take()

    def interrupt(event):
        if stop.is_set() or faults:  # dropped, or a callback failed: the solve's answer is not used
            event.interrupt()

    # without callbacks a dropped solve runs on until HiGHS looks at its clock
    _subscribe(h, ("cbSimplexInterrupt", "cbIpmInterrupt", "cbMipInterrupt"), interrupt, faults)

    def solve():
        try:
            _use_highs_threads(threads)
            returned.append(h.run())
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
    if failure:
        return f"error: {type(failure[0]).__name__}: {failure[0]}"
    if faults:
        return f"error: a HiGHS callback raised {type(faults[0]).__name__}: {faults[0]}"
    if returned and returned[0] == highspy.HighsStatus.kError:
        return f"error: HiGHS returned an error (model status {_status_name(h.getModelStatus())})"
    return None


def _status_name(ms) -> str:
    """The package's name of a HiGHS model status (e.g. ``"time_limit"``), else HiGHS's own."""
    return _STATUS_NAMES.get(ms.name if hasattr(ms, "name") else str(ms), str(ms).split(".")[-1])


#: The most HiGHS threads a solve may ask for. HiGHS starts its scheduler's threads on a
#: thread's first solve and aborts the whole process (std::terminate) when the system refuses
#: one, which happens near 100 000 here; past a few per core they only slow the solve down.
MAX_HIGHS_THREADS = 256


def highs_thread_count(threads, options) -> int:
    """The thread count a solve asks HiGHS for (``options["threads"]`` over ``threads``; 0 =
    HiGHS's choice), refused by name when HiGHS could not start that many."""
    key, count = ("highs", (options or {})["threads"]) if "threads" in (options or {}) else ("threads", threads or 0)
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 0 <= count <= MAX_HIGHS_THREADS:
        where = "highs: option 'threads'" if key == "highs" else "threads"
        raise ValueError(f"{where}: must be an integer from 0 to {MAX_HIGHS_THREADS}, got {count!r}")
    return int(count)


def _solve_highs(model, time_limit, mip_rel_gap, threads, random_seed, options, start=None) -> SolverResult:
    t0 = time.perf_counter()
    count = highs_thread_count(threads, options)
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
                raise ValueError(f"highs: HiGHS rejected option {key!r} = {value!r}")
    except ValueError:
        raise
    except Exception as exc:  # the solver failing is reported, never raised: the caller gets a fallback
        return SolverResult(
            f"error: {type(exc).__name__}: {exc}", None, np.nan, np.nan, np.inf, time.perf_counter() - t0
        )
    # HiGHS checks its clock only between long steps (its root LP takes 0.1-0.3 s at 40 objects),
    # so it may answer long after its time limit; the plan does not wait for it, but keeps the
    # last improving solution HiGHS reported on the way.
    latest: list = []

    def improved(event):
        out = event.data_out
        latest[:] = [
            (
                float(out.objective_function_value),
                np.array(out.mip_solution, dtype=np.float64),
                float(out.mip_dual_bound),
            )
        ]

    faults: list[BaseException] = []
    _subscribe(h, ("cbMipImprovingSolution",), improved, faults)  # without callbacks a dropped solve returns nothing
    failed = _run_by(h, count, t0 + float(time_limit) + DEADLINE_GRACE, faults)
    if failed == "deadline" and latest:
        objective, x, bound = latest[0]
        gap = abs(bound - objective) / max(abs(objective), 1.0) if np.isfinite(bound) else np.inf
        return SolverResult("deadline", x, objective, bound, gap, time.perf_counter() - t0)
    if failed:
        return SolverResult(failed, None, np.nan, np.nan, np.inf, time.perf_counter() - t0)
    try:
        name = _status_name(h.getModelStatus())
        info = h.getInfo()
        has_solution = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
        col_value = np.asarray(h.getSolution().col_value, dtype=np.float64) if has_solution else None
        objective = float(info.objective_function_value) if has_solution else np.nan
        bound = float(info.mip_dual_bound)
        gap = float(info.mip_gap) if has_solution else np.inf
    except Exception as exc:  # as above: reported, the caller gets a fallback
        status = f"error: reading HiGHS's answer: {type(exc).__name__}: {exc}"
        return SolverResult(status, None, np.nan, np.nan, np.inf, time.perf_counter() - t0)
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
                return SolverResult(
                    "error: GLPK could not read the model", None, np.nan, np.nan, np.inf, time.perf_counter() - t0
                )
        smcp = glpk.glp_smcp()
        glpk.glp_init_smcp(smcp)
        smcp.msg_lev = glpk.GLP_MSG_OFF
        smcp.tm_lim = max(1, int(1000 * time_limit))
        glpk.glp_simplex(lp, smcp)
        if glpk.glp_get_status(lp) != glpk.GLP_OPT:
            return SolverResult(
                "error: GLPK's LP relaxation did not solve", None, np.nan, np.nan, np.inf, time.perf_counter() - t0
            )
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
