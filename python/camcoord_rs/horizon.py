"""The receding-horizon controller (docs/method.md §7), independent of
any simulator.

It takes observations and returns camera commands, so a real camera system can drive it::

    ctrl = RecedingHorizon(rig, bank, dt)
    while running:
        command = ctrl.next_command()     # camera state for the next step (replans when due)
        ...move the cameras, wait one step, detect objects...
        ctrl.predict()                    # a-priori estimates for this step
        ctrl.update(mask, z)              # correct the filters of the objects in view
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import finite_array, positive_int, step_duration
from .belief import LostBeliefs
from .kinematics import braking_plan_accels
from .options import ImprovedPolicy, SolverOptions
from .planner import Plan, braking_plan, plan, solver_options
from .policy import MODES, cycle_inputs, executed_steps
from .rig import CameraRig, CameraState
from .targets import SEARCH_POINTS, SearchTargets
from .tour import TOUR_STEPS, tour_boosted
from .tracking import KalmanBank, lambda_max

#: Searches of a real-time cycle's look search. One, not one per core: on 2 cores it tracks as
#: well in the closed loop and its cycles overrun their 0.1 s budget less often.
REALTIME_LOOK_SEARCHES = 1


def loop_options(options: SolverOptions, realtime: bool, execute: int, dt: float) -> SolverOptions:
    """``options`` as every cycle of a receding horizon uses them: in real time the budget is
    the executed segment's duration, execute · Δt, and the look search runs
    :data:`REALTIME_LOOK_SEARCHES` (unless ``look_searches`` or a work limit says otherwise);
    ``neighbourhood = "auto"`` is off in the loop, where the centred looks track better."""
    changes: dict = {}
    if realtime:
        changes["time_limit"] = execute * dt
        if not options.look_searches and not options.work_limit:
            changes["look_searches"] = REALTIME_LOOK_SEARCHES
    if options.neighbourhood == "auto":
        changes["neighbourhood"] = "off"
    return options.replace(**changes) if changes else options


@dataclass(frozen=True)
class CycleRecord:
    """Solver outcome of one planning cycle."""

    step: int
    status: str
    source: str
    objective: float
    solver_objective: float
    bound: float
    gap: float
    solve_time: float
    wall_time: float


def shifted_looks(previous: Plan, executed: int, objects: int, shape) -> np.ndarray:
    """The previous plan's looks at the first ``objects`` targets (the objects' predicted means,
    not search or sweep points, which each cycle draws afresh) from step ``executed`` on, as an
    (m, n, p) ``shape`` array: where the next cycle's look search starts (``plan``'s
    ``reach_start``)."""
    start = np.zeros(shape, dtype=bool)
    kept = min(shape[2], previous.looks.shape[2] - executed)
    cols = min(objects, shape[1], previous.looks.shape[1])
    if kept > 0 and cols > 0:
        start[:, :cols, :kept] = previous.looks[:, :cols, executed : executed + kept]
    return start


def shifted_accels(rig: CameraRig, previous: Plan, executed: int, dt: float):
    """The previous plan's accelerations from step ``executed`` on, extended by braking to
    the full horizon: the natural first guess for the next cycle (m, p, 2)."""
    # The previous plan's last acceleration moved nothing there; here it would, so braking
    # starts at that step already.
    tail = previous.accels[:, executed:-1]
    brake_now = np.clip(-previous.rates[:, -1] / dt, rig.accel_limits[..., 0], rig.accel_limits[..., 1])
    end = CameraState(previous.angles[:, -1], previous.rates[:, -1], brake_now)
    return np.concatenate([tail, braking_plan_accels(rig, end, executed + 1, dt)], axis=1)


class RecedingHorizon:
    """Plan p steps, execute e of them, update the filters, repeat.

    With ``work_limit`` every cycle is bounded by work instead of wall time: the look search
    runs that many rounds per search and no solver runs, so a run gives the same result on any
    machine and under any load (a real-time run does not: how far the search gets within the
    budget depends on both). With ``realtime`` too, the cycles still warm-start from the previous
    plan; the clock is not used.

    Parameters
    ----------
    rig : CameraRig
    bank : KalmanBank
        One filter per tracked object; updated in place by :meth:`predict` / :meth:`update`.
    dt : float
        Step length (must equal the bank's).
    horizon : int
        Planning steps p (paper: 30), step 0 being the current state.
    execute : int, optional
        Steps e < p executed per plan. Default: the paper's 15 in the paper mode, the policy's
        ``execute`` (5) in the improved mode.
    state : CameraState, optional
        Initial camera state (default: at rest at the mount orientation).
    mode : {"paper", "improved"}
        Observation policy (:mod:`camcoord_rs.policy`); ``policy`` tunes the improved one.
    policy : ImprovedPolicy, optional
        The improved mode's settings (default: its defaults).
    options : SolverOptions, optional
        How each cycle is solved (see :func:`~camcoord_rs.plan`); ``**settings`` are its fields
        by name, applied over it (e.g. ``time_limit=0.5``, ``work_limit=80``, ``solver="glpk"``).
        ``neighbourhood = "auto"`` is off in the loop: its plans earn more per cycle but put
        looks at the edge of the view, which miss more often in closed loop.
    realtime : bool
        Bound every cycle by the wall time its executed segment lasts, ``execute · dt``
        seconds (preprocessing included), instead of ``time_limit``, and warm-start every
        solve with the previous plan shifted by the executed steps (its look search going on
        from that plan's looks).
    warm_start : bool, optional
        Warm-start with the shifted previous plan (default: on when ``realtime``).
    truth : callable, optional
        ``truth(q)`` → (n, q, 3) true positions now (step 0) and over the next q − 1 steps, e.g.
        :meth:`PaperWorld.future_positions <camcoord_rs.sim.world.PaperWorld.future_positions>`.
        A diagnostic, the **clairvoyant** planner: it plans on these instead of the filters'
        means, with the filters' uncertainty still setting the weights, and (improved mode)
        without search points or σ-margins (:func:`~camcoord_rs.policy.cycle_inputs` with
        ``clairvoyant``);
        in the paper mode the looks stay where the paper puts them, on the view's edge, where
        solver tolerances can turn one into a miss. What it tracks is what better estimates
        alone could give this planner on this rig.
    seed : int
        Seed of the planner's own random draws: the particle beliefs of lost objects (improved
        mode, :mod:`camcoord_rs.belief`).
    backend : {"rust", "numpy"}
        Preprocessing kernels, passed to :func:`~camcoord_rs.plan` every cycle.

    Attributes
    ----------
    options : SolverOptions
        What every cycle is solved with (its ``time_limit`` the real-time budget in real time).
    beliefs : LostBeliefs or None
        The particle beliefs of the objects the filters have lost, which :meth:`predict` and
        :meth:`update` keep and the improved mode's search plans on; None when not used (paper
        mode, no search, or the clairvoyant planner).
    """

    def __init__(
        self,
        rig: CameraRig,
        bank: KalmanBank,
        dt,
        horizon: int = 30,
        execute: int | None = None,
        state: CameraState | None = None,
        mode: str = "paper",
        policy: ImprovedPolicy | None = None,
        options: SolverOptions | None = None,
        realtime: bool = False,
        warm_start: bool | None = None,
        truth=None,
        seed: int = 0,
        backend: str = "rust",
        **settings,
    ):
        self.rig, self.bank = rig, bank
        seed = positive_int("seed", seed, minimum=0)
        if truth is not None and not callable(truth):
            raise ValueError(f"truth: must be callable (steps -> (n, steps, 3) positions), got {type(truth).__name__}")
        self.truth = truth
        self.dt = step_duration(dt)
        if abs(self.dt - bank.dt) > 1e-12 * self.dt:
            raise ValueError(f"dt: {self.dt} differs from the bank's dt {bank.dt}")
        self.horizon = positive_int("horizon", horizon, minimum=2)
        if mode not in MODES:
            raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
        if policy is not None and not isinstance(policy, ImprovedPolicy):
            raise ValueError(f"policy: expected an ImprovedPolicy, got {type(policy).__name__}")
        self.mode, self.policy = mode, policy or ImprovedPolicy()
        self.execute = positive_int("execute", executed_steps(mode, self.policy) if execute is None else execute)
        if self.execute >= self.horizon:
            raise ValueError(f"execute: must be < horizon ({self.horizon}), got {self.execute}")
        self.state = CameraState.zeros(rig.m) if state is None else state
        rig.check_state(self.state)
        self.realtime = bool(realtime)
        self.warm_start = self.realtime if warm_start is None else bool(warm_start)
        self.backend = backend
        self.options = loop_options(solver_options(options, **settings), self.realtime, self.execute, self.dt)
        # a real-time cycle bounded by the clock (a work limit replaces the clock)
        self._timed = self.realtime and not self.options.work_limit
        self.current_plan: Plan | None = None
        #: (state, positions, weights, model options) the latest plan was made from, e.g. to
        #: export its model with build_milp(rig, state, positions, weights, dt, **options)
        self.last_problem: tuple | None = None
        #: the latest cycle's targets (objects, then search and sweep points in the improved mode)
        self.last_targets: SearchTargets | None = None
        self.cycles: list[CycleRecord] = []
        #: the exception of the latest cycle whose planning failed (see :meth:`replan`), else None
        self.last_fault: Exception | None = None
        self.steps_done = 0
        self._k = 0  # steps of the current plan executed so far
        # Seconds by which recent cycles overran the real-time budget. HiGHS checks its clock
        # only now and then (tens of ms late on large models), so the next cycles give it that
        # much less: a feedback loop that keeps cycles on time.
        self._overrun = 0.0
        self._forecast_lambda: np.ndarray | None = None  # (n, steps) λ_max the latest plan was made with
        self.beliefs: LostBeliefs | None = None
        if mode == "improved" and truth is None and self.policy.max_searched > 0:
            # one cluster for the mean and one for each search point
            self.beliefs = LostBeliefs(
                bank.n, bank.transition, bank.process_noise, clusters=1 + SEARCH_POINTS, seed=seed
            )

    def replan(self) -> Plan:
        """Forecast, weigh, solve the MILP; the new plan starts at the current state.

        A cycle whose planning fails (an exception in the policy, the starting plans or the
        solver) does not end the loop: the cycle executes the braking plan, with status
        ``"fallback:error: <type>: <message>"``, the exception is kept in :attr:`last_fault`, and
        the next cycle plans afresh. The filters are not touched by planning, so they stay as
        they were. A ``KeyboardInterrupt`` stops the solve at once and propagates, leaving the
        controller as it was before the cycle (the next :meth:`next_command` replans)."""
        import time

        t0 = time.perf_counter()
        pos, pos_cov, lam = self.bank.forecast(self.horizon, return_lambda_max=True)
        clairvoyant = self.truth is not None
        if clairvoyant:
            pos = finite_array("truth(steps)", self.truth(self.horizon), pos.shape)
        try:
            new, targets, problem = self._plan_cycle(t0, pos, pos_cov, lam)
            self.last_targets, self.last_problem = targets, problem
        except Exception as exc:  # noqa: BLE001 - named in the cycle's status, kept in last_fault
            self.last_fault = exc
            self.last_targets = SearchTargets.plain(pos)
            status = f"fallback:error: {type(exc).__name__}: {exc}"
            try:
                new = braking_plan(self.rig, self.state, self.bank.n, self.horizon, self.dt, status)
            except ValueError as hopeless:
                raise hopeless from exc
        self._forecast_lambda = lam
        if self._timed:
            over = (time.perf_counter() - t0) - self.options.time_limit
            self._overrun = min(max(self._overrun + 0.5 * over, 0.0), 0.5 * self.options.time_limit)
        self.current_plan, self._k = new, 0
        self.cycles.append(
            CycleRecord(
                self.steps_done,
                new.status,
                new.source,
                new.objective,
                new.solver_objective,
                new.bound,
                new.gap,
                new.solve_time,
                time.perf_counter() - t0,
            )
        )
        return new

    def _plan_cycle(self, t0: float, pos, pos_cov, lam) -> tuple[Plan, SearchTargets, tuple]:
        """One cycle's plan from the forecast (positions, covariances and λ_max over p steps), its
        targets and its problem (what :attr:`last_problem` keeps); nothing of the controller changes."""
        import time

        inputs = cycle_inputs(
            self.mode,
            self.rig,
            pos,
            pos_cov,
            lam,
            self.execute,
            self.policy,
            self.backend,
            beliefs=self.beliefs,
            clairvoyant=self.truth is not None,
        )
        targets = inputs.pop("targets")
        weights, pos = inputs.pop("weights"), inputs.pop("objects")
        if self.mode == "improved" and self.policy.tour_boost != 1.0:
            weights = self._tour_weights(weights, targets)
        problem = (self.state, pos, weights, dict(inputs, tighten=self.options.tighten, backend=self.backend))
        starts, reach_start = None, None
        if self.warm_start and self.current_plan is not None:
            starts = {"previous": shifted_accels(self.rig, self.current_plan, self._k, self.dt)}
            if self.options.reach:  # the look search goes on from the previous plan's looks
                reach_start = shifted_looks(self.current_plan, self._k, self.bank.n, (self.rig.m,) + np.shape(weights))
        options = self.options
        if self._timed:  # the forecast and weights above come out of the same budget
            budget = options.time_limit
            options = options.replace(time_limit=max(budget - (time.perf_counter() - t0) - self._overrun, 1e-3))
        new = plan(
            self.rig,
            self.state,
            pos,
            weights,
            self.dt,
            options,
            warm_starts=starts,
            reach_start=reach_start,
            backend=self.backend,
            **inputs,
        )
        return new, targets, problem

    def _tour_weights(self, weights, targets: SearchTargets) -> np.ndarray:
        """``weights`` (targets, p) with the targets of the objects :func:`tour_boosted` picks
        multiplied by ``policy.tour_boost`` (``targets`` the cycle's); the tour is planned on a forecast over
        :data:`~camcoord_rs.tour.TOUR_STEPS` steps (on the truth for the clairvoyant planner)."""
        pos, _, lam = self.bank.forecast(TOUR_STEPS, return_lambda_max=True)
        if self.truth is not None:
            pos = finite_array("truth(steps)", self.truth(TOUR_STEPS), pos.shape)
        boost = tour_boosted(
            self.rig, self.state, pos, lam, targets.searched, self.horizon, self.dt, backend=self.backend
        )
        return np.asarray(np.where(boost[targets.objects][:, None], weights * self.policy.tour_boost, weights))

    def resync(self, state: CameraState) -> None:
        """Plan the next cycle from ``state`` (e.g. the pose the heads report, :mod:`camcoord_rs.
        heads`) instead of the state the current plan commanded: the current plan is dropped and
        the next :meth:`next_command` replans. ``state`` must lie within the rig's bounds."""
        self.rig.check_state(state)
        self.state = state
        if self.current_plan is not None:
            self._k = max(self._k, self.execute)

    @property
    def replan_due(self) -> bool:
        """True when the next :meth:`next_command` will plan a new cycle first."""
        return self.current_plan is None or self._k >= self.execute

    def next_command(self) -> CameraState:
        """Camera state to apply at the next step; replans after every ``execute`` steps."""
        if self.replan_due:
            self.replan()
        assert self.current_plan is not None
        self._k += 1
        self.steps_done += 1
        self.state = self.current_plan.state_at(self._k)
        return self.state

    def planned_looks(self, means_only: bool = False) -> np.ndarray:
        """(n,) bool: the objects the executing plan pays a look at, at the step the latest
        :meth:`next_command` commanded: at any of the object's targets (its predicted mean, or in
        the improved mode a search or sweep point), or with ``means_only`` at its predicted mean.
        All False before the first command."""
        n = self.bank.n
        if self.current_plan is None or self._k == 0:
            return np.zeros(n, dtype=bool)
        assert self.last_targets is not None
        looks = np.asarray(self.current_plan.looks[:, :, self._k].any(axis=0))  # (targets,), the first n the means
        if means_only:
            return looks[:n].copy()
        return np.bincount(self.last_targets.objects, weights=looks, minlength=n)[:n] > 0

    def forecast_lambda(self) -> np.ndarray:
        """(n,) λ_max of each object's position covariance at the step the latest
        :meth:`next_command` commanded, as the forecast the executing plan was made from
        predicted it (what the planner believed when it chose the looks of that step; the filters'
        own a-priori value is lower once a sighting in between has updated them). NaN before the
        first command."""
        if self._forecast_lambda is None or self._k == 0:
            return np.full(self.bank.n, np.nan)
        return self._forecast_lambda[:, self._k].copy()

    def predict(self) -> None:
        """Advance the filters (a-priori estimates) and the lost objects' beliefs to the current step."""
        self.bank.predict()
        if self.beliefs is not None:
            self.beliefs.predict()

    def update(self, mask, z) -> None:
        """Correct the filters of the objects in view (``mask`` (n,) bool, ``z`` (n, 3)), and tell
        the lost objects' beliefs where the cameras looked (at :attr:`state`, this step's command)."""
        self.bank.update(mask, z)
        if self.beliefs is not None:
            bank = self.bank
            self.beliefs.update(
                self.rig,
                self.state.angles,
                np.asarray(mask, dtype=bool),
                bank.means,
                bank.covs,
                lambda_max(bank.position_covs, backend=bank.backend),
                bank.restarts,
            )
