"""The receding-horizon controller of SPEC §7, independent of any simulator.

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

from ._validate import finite_array, positive_int, positive_scalar
from .rig import CameraRig, CameraState
from .policy import (MODES, SEARCH_POINTS, ImprovedPolicy, clairvoyant_policy, cycle_inputs, executed_steps,
                     forecast_steps, tour_boosted)
from .solve import WORK_SEARCHES, Plan, braking_plan_accels, plan
from .belief import LostBeliefs
from .tracking import KalmanBank, lambda_max

#: Searches of a real-time cycle's look search. One, not one per core: on 2 cores it tracks as
#: well in the closed loop and its cycles overran their 0.1 s budget 3.5 times less often
#: (14 against 50 of 3200 cycles at 20 objects; docs/tracking-history.md, session 33).
REALTIME_LOOK_SEARCHES = 1


def look_searches_of(look_searches: int | None, realtime: bool, work_limit: int | None) -> int | None:
    """The searches each cycle's look search runs (:func:`plan`'s ``reach_searches``):
    ``look_searches`` when given, else :data:`WORK_SEARCHES` with a ``work_limit`` (it replaces
    the clock), :data:`REALTIME_LOOK_SEARCHES` in a real-time cycle bounded by the clock; None,
    one per core, in a cycle with a time limit."""
    if look_searches is not None:
        return positive_int("look_searches", look_searches)
    if work_limit is not None:
        return WORK_SEARCHES
    return REALTIME_LOOK_SEARCHES if realtime else None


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
        start[:, :cols, :kept] = previous.looks[:, :cols, executed:executed + kept]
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
    """Plan p steps, execute e of them, update the filters, repeat (SPEC §7).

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
    time_limit, mip_rel_gap, threads, backend, solver
        Passed to :func:`plan` every cycle.
    realtime : bool
        Bound every cycle by the wall time its executed segment lasts, ``execute · dt``
        seconds (preprocessing included), instead of ``time_limit``, and warm-start every
        solve with the previous plan shifted by the executed steps.
    warm_start : bool, optional
        Warm-start with the shifted previous plan (default: on when ``realtime``).
    look_start : bool
        When warm-starting, also start the look search from the previous plan's looks at the
        objects, shifted by the executed steps (``plan(..., reach_start=...)``), so that each
        cycle's search goes on from the last one's instead of from scratch (docs/tracking-history.md,
        session 32). Changes no optimum.
    tighten, greedy : bool
        Solve the stronger model with the paper's optimum (see :func:`build_milp`); start every
        solve from the greedy plan (see :func:`plan`).
    neighbourhood : bool or None
        Large-neighbourhood search instead of the whole model (see :func:`plan`; None: on for
        short budgets). Off by default: its plans earn more per cycle but put looks at the edge
        of the view, which miss more often in closed loop (83 % vs 94 % of planned looks hit at
        5 objects; docs/tracking-history.md, "How the defaults were chosen"), and tracking suffers.
    pair_gap : int, optional
        Valid inequalities for pairs of looks one camera cannot both make (see :func:`build_milp`).
    reach : bool
        Also start every solve from the reachable-set look search (see :func:`plan`). In real time
        at 20 objects it raises the share of object-steps tracked from 53 % to 77 % in the paper
        mode and, with the improved mode's defaults, from 81 % to 89 % (docs/tracking-history.md,
        "The look search on reachable sets (session 10)").
    mode : {"paper", "improved"}
        Observation policy (:mod:`camcoord_rs.policy`); ``policy`` tunes the improved one.
    truth : callable, optional
        ``truth(q)`` → (n, q, 3) true positions now (step 0) and over the next q − 1 steps, e.g.
        :meth:`PaperWorld.future_positions <camcoord_rs.sim.world.PaperWorld.future_positions>`.
        A diagnostic, the **clairvoyant** planner: it plans on these instead of the filters'
        means, with the filters' uncertainty still setting the weights, and (improved mode)
        without search points or σ-margins (:func:`~camcoord_rs.policy.clairvoyant_policy`);
        in the paper mode the looks stay where the paper puts them, on the view's edge, where
        solver tolerances can turn one into a miss. What it tracks is what better estimates
        alone could give this planner on this rig.
    work_limit : int, optional
        Bound every cycle by work instead of wall time (see :func:`plan`): the look search runs
        this many rounds per search and no solver runs, so a run gives the same result on any
        machine and under any load (a real-time run does not: how far the search gets within
        the budget depends on both). With ``realtime`` the cycles still warm-start from the
        previous plan; ``time_limit`` and the real-time budget are not used.
    look_searches : int, optional
        Independent searches of each cycle's look search (:func:`plan`'s ``reach_searches``).
        Default: :data:`REALTIME_LOOK_SEARCHES` in real time, :data:`WORK_SEARCHES` with
        ``work_limit``, else one per core (:func:`look_searches_of`).
    seed : int
        Seed of the planner's own random draws: the particle beliefs of lost objects (improved
        mode with ``policy.search_belief = "particles"``, :mod:`camcoord_rs.belief`).

    Attributes
    ----------
    beliefs : LostBeliefs or None
        The particle beliefs of the objects the filters have lost, which :meth:`predict` and
        :meth:`update` keep and the improved mode's search plans on; None when not used (paper
        mode, ``search_belief = "gaussian"``, no search, or the clairvoyant planner).
    """

    def __init__(self, rig: CameraRig, bank: KalmanBank, dt, horizon: int = 30, execute: int | None = None,
                 state: CameraState | None = None, time_limit: float = 10.0, mip_rel_gap: float = 1e-4,
                 threads: int | None = None, backend: str = "rust", solver: str = "highs", realtime: bool = False,
                 warm_start: bool | None = None, tighten: bool = True, mode: str = "paper",
                 policy: ImprovedPolicy | None = None, greedy: bool = True, neighbourhood: bool | None = False,
                 pair_gap: int | None = None, truth=None, reach: bool = True, seed: int = 0,
                 work_limit: int | None = None, look_start: bool = True, look_searches: int | None = None):
        self.rig, self.bank = rig, bank
        seed = positive_int("seed", seed, minimum=0)
        if truth is not None and not callable(truth):
            raise ValueError(f"truth: must be callable (steps -> (n, steps, 3) positions), got {type(truth).__name__}")
        self.truth = truth
        self.dt = positive_scalar("dt", dt)
        if abs(self.dt - bank.dt) > 1e-12 * self.dt:
            raise ValueError(f"dt: {self.dt} differs from the bank's dt {bank.dt}")
        self.horizon = positive_int("horizon", horizon, minimum=2)
        if mode not in MODES:
            raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
        self.mode, self.policy = mode, policy
        self.execute = positive_int("execute", executed_steps(mode, policy) if execute is None else execute)
        if self.execute >= self.horizon:
            raise ValueError(f"execute: must be < horizon ({self.horizon}), got {self.execute}")
        self.state = CameraState.zeros(rig.m) if state is None else state
        rig.check_state(self.state)
        self.realtime = bool(realtime)
        self.warm_start = self.realtime if warm_start is None else bool(warm_start)
        self.look_start = bool(look_start)
        budget = self.execute * self.dt if self.realtime else time_limit
        if pair_gap is not None:  # checked here, not at the first cycle
            pair_gap = positive_int("pair_gap", pair_gap, minimum=0)
        if work_limit is not None:
            work_limit = positive_int("work_limit", work_limit, minimum=0)
        # a real-time cycle bounded by the clock (a work limit replaces the clock)
        self._timed = self.realtime and work_limit is None
        self.plan_options = dict(time_limit=budget, mip_rel_gap=mip_rel_gap, threads=threads, backend=backend,
                                 solver=solver, tighten=tighten, greedy=greedy, neighbourhood=neighbourhood,
                                 pair_gap=pair_gap, reach=bool(reach), work_limit=work_limit,
                                 reach_searches=look_searches_of(look_searches, self.realtime, work_limit))
        self.current_plan: Plan | None = None
        #: (state, positions, weights, model options) the latest plan was made from, e.g. to
        #: export its model with build_milp(rig, state, positions, weights, dt, **options)
        self.last_problem: tuple | None = None
        #: the latest cycle's targets (objects, then search and sweep points in the improved mode)
        self.last_targets = None
        self.cycles: list[CycleRecord] = []
        self.steps_done = 0
        self._k = 0  # steps of the current plan executed so far
        # Seconds by which recent cycles overran the real-time budget. HiGHS checks its clock
        # only now and then (tens of ms late on large models), so the next cycles give it that
        # much less: a feedback loop that keeps cycles on time.
        self._overrun = 0.0
        self._forecast_lambda: np.ndarray | None = None  # (n, steps) λ_max the latest plan was made with
        pol = policy or ImprovedPolicy()
        self.beliefs: LostBeliefs | None = None
        if (mode == "improved" and truth is None and pol.search_belief == "particles" and pol.search_spread > 0
                and pol.max_searched > 0):
            self.beliefs = LostBeliefs(bank.n, bank.transition, bank.process_noise, pol.belief_particles,
                                       pol.belief_start, pol.belief_miss_weight,
                                       clusters=1 + SEARCH_POINTS, seed=seed)  # the mean and each search point

    def replan(self) -> Plan:
        """Forecast, weigh (41), solve the MILP; the new plan starts at the current state."""
        import time

        t0 = time.perf_counter()
        steps = forecast_steps(self.mode, self.horizon, self.policy)
        pos, pos_cov, lam = self.bank.forecast(steps, return_lambda_max=True)
        self._forecast_lambda = lam
        policy = self.policy
        if self.truth is not None:
            pos = finite_array("truth(steps)", self.truth(steps), pos.shape)
            policy = clairvoyant_policy(policy)
        inputs = cycle_inputs(self.mode, self.rig, pos, pos_cov, lam, self.execute, policy, self.bank.backend,
                              unobserved=self.bank.unobserved, beliefs=self.beliefs)
        self.last_targets = inputs.pop("targets")
        weights, pos = inputs.pop("weights"), inputs.pop("objects")
        pol = policy or ImprovedPolicy()
        if self.mode == "improved" and pol.tour_boost != 1.0:
            weights = self._tour_weights(weights, pol)
        model_options = dict(inputs, **{k: self.plan_options[k] for k in ("tighten", "backend", "pair_gap")})
        self.last_problem = (self.state, pos, weights, model_options)
        starts = None
        options = dict(self.plan_options)
        if self.warm_start and self.current_plan is not None:
            starts = {"previous": shifted_accels(self.rig, self.current_plan, self._k, self.dt)}
            if self.look_start and options["reach"]:
                options["reach_start"] = shifted_looks(self.current_plan, self._k, self.bank.n,
                                                       (self.rig.m,) + np.shape(weights))
        budget = options["time_limit"]
        timed = self._timed
        if timed:  # the forecast and weights above come out of the same budget
            options["time_limit"] = max(budget - (time.perf_counter() - t0) - self._overrun, 1e-3)
        new = plan(self.rig, self.state, pos, weights, self.dt, warm_starts=starts, **inputs, **options)
        if timed:
            over = (time.perf_counter() - t0) - budget
            self._overrun = min(max(self._overrun + 0.5 * over, 0.0), 0.5 * budget)
        self.current_plan, self._k = new, 0
        self.cycles.append(CycleRecord(self.steps_done, new.status, new.source, new.objective, new.solver_objective,
                                       new.bound, new.gap, new.solve_time, time.perf_counter() - t0))
        return new

    def _tour_weights(self, weights, pol: ImprovedPolicy) -> np.ndarray:
        """``weights`` (targets, p) with the targets of the objects :func:`tour_boosted` picks
        multiplied by ``pol.tour_boost``; the tour is planned on a forecast over ``pol.tour_steps``
        steps (on the truth for the clairvoyant planner)."""
        steps = pol.tour_steps
        pos, _, lam = self.bank.forecast(steps, return_lambda_max=True)
        if self.truth is not None:
            pos = finite_array("truth(steps)", self.truth(steps), pos.shape)
        boost = tour_boosted(self.rig, self.state, pos, lam, self.last_targets.searched, pol, self.horizon, self.dt,
                             backend=self.bank.backend)
        return np.where(boost[self.last_targets.objects][:, None], weights * pol.tour_boost, weights)

    @property
    def replan_due(self) -> bool:
        """True when the next :meth:`next_command` will plan a new cycle first."""
        return self.current_plan is None or self._k >= self.execute

    def next_command(self) -> CameraState:
        """Camera state to apply at the next step; replans after every ``execute`` steps."""
        if self.replan_due:
            self.replan()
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
        looks = self.current_plan.looks[:, :, self._k].any(axis=0)  # (targets,), the first n the means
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
            self.beliefs.update(self.rig, self.state.angles, np.asarray(mask, dtype=bool), bank.means, bank.covs,
                                lambda_max(bank.position_covs, backend=bank.backend), bank.restarts)
