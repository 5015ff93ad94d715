"""The paper's experiment (docs/method.md §8) run closed-loop — world ↔ receding-horizon controller —
and the output folder a reader checks: metrics as JSON and CSV, the resolved scenario,
per-run trajectories and the figures."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .files import replaced_on_success, write_text
from .horizon import CycleRecord, RecedingHorizon
from .milp import build_milp
from .scenario import Scenario
from .sim.metrics import METRIC_NAMES, TRACKED, look_statistics, step_metrics, visit_statistics
from .sim.world import PaperWorld
from .summary import run_summary
from .tracking import KalmanBank, lambda_max, revisit_period

#: Per-step series recorded besides the metrics (49)–(52).
EXTRA_SERIES = ("solve_time", "gap", "status", "source", "in_view", "tracked_share")


@dataclass
class RunResult:
    """One simulation: ``objects`` objects, one seed.

    Attributes
    ----------
    series : dict of lists, each of length ``steps``
        ``step``, ``time``, the metrics of :data:`METRIC_NAMES`, and of the cycle that planned the
        step: ``solve_time`` (s), ``gap`` (None where no solution), ``status``, ``source``; and
        ``in_view`` (objects measured at that step).
    cycles : list of CycleRecord
        One per planning cycle.
    trajectory : dict of arrays
        ``true_pos`` and ``est_pos`` (steps, n, 3) (a-priori estimates), ``observed`` (steps, n)
        bool, ``respawned`` (steps, n) bool (object j landed at that step and a new one took its
        place), ``planned`` (steps, n) bool (the executing plan paid a look at object j at that
        step, :meth:`RecedingHorizon.planned_looks`; ``planned_at_mean`` the same for looks at its
        predicted mean, not a search or sweep point), ``lambda_max`` (steps, n) (λ_max of each
        a-priori position covariance, whose maximum is metric (52)), ``forecast_lambda`` (steps, n)
        (the same as the executing plan's forecast predicted it,
        :meth:`RecedingHorizon.forecast_lambda`), ``camera_angles``, ``camera_rates`` and
        ``camera_accels`` (steps, m, 2) (the commands executed), ``camera_positions`` (m, 3),
        ``mount`` (m, 2), ``fov`` (m, 2), ``dt``.
    """

    objects: int
    seed: int
    series: dict[str, list]
    cycles: list[CycleRecord]
    trajectory: dict[str, np.ndarray] = field(repr=False)

    @property
    def label(self) -> str:
        return f"n{self.objects}_seed{self.seed}"


def simulate(
    scenario: Scenario,
    objects: int,
    seed: int,
    backend: str = "rust",
    progress: Callable[[int, dict], None] | None = None,
    export_mps: dict[int, Path] | None = None,
) -> RunResult:
    """Simulate ``scenario.run.steps`` steps with ``objects`` objects.

    Step t = 1..steps: the world moves, the filters predict (metrics over these a-priori
    estimates), the objects inside some camera's view are measured and their filters updated.
    ``progress(t, info)`` is called after every step; ``export_mps`` maps planning cycles
    (0-based) to the MPS files their models are written to.
    """
    s = scenario
    run = s.run
    world = PaperWorld(s, objects, seed)
    p0 = s.tracking.initial_var * np.eye(9)
    bank = KalmanBank(
        world.states,
        np.tile(p0, (objects, 1, 1)),
        run.dt,
        s.objects.accel_noise_var,
        s.tracking.meas_var,
        backend=backend,
    )
    ctrl = RecedingHorizon(
        world.rig,
        bank,
        run.dt,
        run.horizon,
        s.cycle_execute,
        mode=s.planner.mode,
        policy=s.improved,
        options=s.solver,
        realtime=s.planner.realtime,
        truth=world.future_positions if s.planner.clairvoyant else None,
        seed=seed,
        backend=backend,
    )
    series: dict[str, list] = {"step": [], "time": [], **{k: [] for k in METRIC_NAMES}, **{k: [] for k in EXTRA_SERIES}}
    m = world.rig.m
    traj = {
        "true_pos": np.empty((run.steps, objects, 3)),
        "est_pos": np.empty((run.steps, objects, 3)),
        "observed": np.empty((run.steps, objects), dtype=bool),
        "respawned": np.empty((run.steps, objects), dtype=bool),
        "planned": np.empty((run.steps, objects), dtype=bool),
        "planned_at_mean": np.empty((run.steps, objects), dtype=bool),
        "lambda_max": np.empty((run.steps, objects)),
        "forecast_lambda": np.empty((run.steps, objects)),
        "camera_angles": np.empty((run.steps, m, 2)),
        "camera_rates": np.empty((run.steps, m, 2)),
        "camera_accels": np.empty((run.steps, m, 2)),
    }
    for t in range(1, run.steps + 1):
        planning = ctrl.replan_due
        command = ctrl.next_command()
        traj["planned"][t - 1] = ctrl.planned_looks()
        traj["planned_at_mean"][t - 1] = ctrl.planned_looks(means_only=True)
        traj["forecast_lambda"][t - 1] = ctrl.forecast_lambda()
        if planning and export_mps and len(ctrl.cycles) - 1 in export_mps:
            assert ctrl.last_problem is not None
            state, pos, weights, options = ctrl.last_problem
            build_milp(world.rig, state, pos, weights, run.dt, **options).write_mps(export_mps[len(ctrl.cycles) - 1])
        respawned = world.step()
        traj["respawned"][t - 1] = respawned
        ctrl.predict()
        if respawned.any():  # a new object is detected at its spawn: its filter restarts there
            idx = np.flatnonzero(respawned)
            bank.reset(idx, world.states[idx], np.tile(p0, (idx.size, 1, 1)))
        lam = lambda_max(bank.position_covs, backend=backend)
        traj["lambda_max"][t - 1] = lam
        metrics = step_metrics(world.positions, bank.positions, bank.position_covs, lam=lam)
        traj["true_pos"][t - 1] = world.positions
        traj["est_pos"][t - 1] = bank.positions
        traj["camera_angles"][t - 1] = command.angles
        traj["camera_rates"][t - 1] = command.rates
        traj["camera_accels"][t - 1] = command.accels
        _, seen, z = world.observe(command.angles)
        traj["observed"][t - 1] = seen
        ctrl.update(seen, z)
        cycle = ctrl.cycles[-1]
        series["step"].append(t)
        series["time"].append(t * run.dt)
        for k, v in metrics.items():
            series[k].append(v)
        series["solve_time"].append(cycle.solve_time)
        series["gap"].append(cycle.gap if math.isfinite(cycle.gap) else None)
        series["status"].append(cycle.status)
        series["source"].append(cycle.source)
        series["in_view"].append(int(seen.sum()))
        if progress is not None:
            progress(
                t,
                {
                    "solve_time": cycle.solve_time,
                    "gap": cycle.gap,
                    "status": cycle.status,
                    "in_view": int(seen.sum()),
                    **metrics,
                },
            )
    traj.update(  # type: ignore[call-overload]  # the rig and Δt beside the per-step arrays
        camera_positions=world.rig.positions.copy(),
        mount=world.rig.mount.copy(),
        fov=world.rig.fov.copy(),
        dt=np.float64(run.dt),
    )
    return RunResult(objects, seed, series, list(ctrl.cycles), traj)


def run_visits(run: RunResult, scenario: Scenario, first: int = 1) -> dict:
    """How often ``run`` saw its objects from step ``first`` on, against what tracking needs, and
    how often its planned looks found them.

    :func:`~camcoord_rs.sim.metrics.visit_statistics` (``visits_per_cycle``,
    ``sighting_gap_p90``) plus ``revisit_period`` (:func:`~camcoord_rs.tracking.revisit_period`
    of the scenario's filter, at the tracking threshold) and ``visits_needed_per_cycle``
    = e·n / revisit_period (None when no period keeps an object tracked); and
    :func:`~camcoord_rs.sim.metrics.look_statistics` (``planned_looks``, ``planned_hit_rate``,
    ``unplanned_sightings``, ``hit_rate_by_uncertainty``) over every planned look, and in
    ``looks_at_mean`` over the looks at an object's predicted mean only (search and sweep points,
    which cover where the object might be instead, are meant to miss more often)."""
    s = scenario
    period = revisit_period(s.run.dt, s.objects.accel_noise_var, s.tracking.meas_var, TRACKED)
    traj = run.trajectory
    execute = s.run.execute
    return {
        **visit_statistics(traj["observed"], traj["respawned"], execute, first),
        "revisit_period": period,
        "visits_needed_per_cycle": execute * run.objects / period if period else None,
        # binned by what the plan believed when it chose the look, not by what the filter
        # knows once a sighting earlier in the cycle has updated it
        **look_statistics(traj["planned"], traj["observed"], traj["forecast_lambda"], first),
        "looks_at_mean": look_statistics(traj["planned_at_mean"], traj["observed"], traj["forecast_lambda"], first),
    }


def _progress_bar(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", disable=not enabled, leave=True, dynamic_ncols=True)

    def update(t, info):
        bar.update(1)
        gap = info["gap"]
        bar.set_postfix(
            solve=f"{info['solve_time']:.2f}s",
            gap="-" if not math.isfinite(gap) else f"{gap:.1%}",
            seen=info["in_view"],
            maxlam=f"{info['max_lambda_max']:.3g}",
            refresh=False,
        )

    return bar, update


def metrics_document(runs: list[RunResult], scenario: Scenario) -> dict:
    """The content of ``metrics.json``.

    ``runs`` lists every simulation (objects, seed, ``visits`` — :func:`run_visits` over the whole
    run — and its series). For convenience the series also stand at top level: as lists when
    there is one run (``doc["max_lambda_max"]``, and ``doc["visits"]``), keyed by object count when
    there is one seed and several counts (``doc["max_lambda_max"]["20"]``).
    """
    doc: dict = {
        "objects": list(scenario.run.objects),
        "seeds": list(scenario.run.seeds),
        "runs": [{"objects": r.objects, "seed": r.seed, "visits": run_visits(r, scenario), **r.series} for r in runs],
    }
    if len(runs) == 1:
        doc.update(runs[0].series)
        doc["objects"] = runs[0].objects
        doc["visits"] = doc["runs"][0]["visits"]
    elif len(scenario.run.seeds) == 1:
        for key in runs[0].series:
            doc[key] = {str(r.objects): r.series[key] for r in runs}
    return doc


def write_outputs(runs: list[RunResult], scenario: Scenario, out_dir: Path, setpoints: str | None = None) -> dict:
    """Write metrics.json, metrics.csv, cycles.csv, scenario.toml and runs/*.npz; with
    ``setpoints`` ("rad" or "deg") also setpoints/<run>.csv, the executed commands as
    time-stamped setpoints for real heads (:func:`~camcoord_rs.heads.setpoint_records`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = metrics_document(runs, scenario)
    write_text(out_dir / "metrics.json", json.dumps(doc, indent=1))
    write_text(out_dir / "scenario.toml", scenario.to_toml())
    keys = list(runs[0].series) if runs else []
    with replaced_on_success(out_dir / "metrics.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["objects", "seed", *keys])
        for r in runs:
            for row in zip(*(r.series[k] for k in keys)):
                w.writerow([r.objects, r.seed, *("" if v is None else v for v in row)])
    with replaced_on_success(out_dir / "cycles.csv") as tmp, open(tmp, "w", newline="") as f:
        fields_ = list(CycleRecord.__dataclass_fields__)
        w = csv.writer(f)
        w.writerow(["objects", "seed", "cycle", *fields_])
        for r in runs:
            for c, rec in enumerate(r.cycles):
                w.writerow([r.objects, r.seed, c, *(getattr(rec, k) for k in fields_)])
    (out_dir / "runs").mkdir(exist_ok=True)
    for r in runs:
        with replaced_on_success(out_dir / "runs" / f"{r.label}.npz") as tmp:
            np.savez_compressed(tmp, **r.trajectory)  # type: ignore[arg-type]
    if setpoints is not None:
        from .heads import setpoint_records, write_setpoints

        if setpoints not in ("rad", "deg"):
            raise ValueError(f'setpoints: must be "rad" or "deg", got {setpoints!r}')
        (out_dir / "setpoints").mkdir(exist_ok=True)
        for r in runs:
            tr = r.trajectory
            steps = np.arange(1, tr["camera_angles"].shape[0] + 1)
            angles, rates, accels = (
                np.swapaxes(tr[k], 0, 1) for k in ("camera_angles", "camera_rates", "camera_accels")
            )
            records = setpoint_records(
                angles,
                rates,
                accels,
                steps * scenario.run.dt,
                degrees=setpoints == "deg",
                accelerations=True,
            )
            records["step"] += 1  # simulation steps count from 1
            write_setpoints(out_dir / "setpoints" / f"{r.label}.csv", records)
    return doc


class ExperimentInterrupted(KeyboardInterrupt):
    """A Ctrl-C during an experiment, raised after the finished runs' outputs are written; its
    message says how many runs finished and where, ``summaries`` holds theirs."""

    def __init__(self, message: str, summaries: list[dict]):
        super().__init__(message)
        self.summaries = summaries


def run_experiment(
    scenario: Scenario,
    out_dir,
    backend: str = "rust",
    show_progress: bool = True,
    figures: bool = True,
    snapshot_step: int | None = None,
    animate: bool = False,
    export_mps: list[int] | None = None,
    label: str = "",
    setpoints: str | None = None,
) -> dict:
    """One simulation per (seed, object count) — the same seed gives the same camera placement
    for every count — then every output file and figure in ``out_dir``. Returns metrics.json's
    content, with the runs' summaries (:func:`~camcoord_rs.summary.run_summary`) under
    ``"summaries"``. ``export_mps`` lists planning cycles (0-based) whose models are written as
    ``runs/<run>_cycle<K>.mps``; ``label`` heads the progress bars (e.g. the mode); ``setpoints``
    ("rad" or "deg") also writes the executed commands as setpoints (:func:`write_outputs`)."""
    out_dir = Path(out_dir)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    run = scenario.run
    cycles_total = -(-run.steps // scenario.cycle_execute)
    for k in export_mps or ():
        if not 0 <= k < cycles_total:
            raise ValueError(f"export_mps: cycle {k} does not exist (the run has cycles 0..{cycles_total - 1})")
    runs: list[RunResult] = []
    try:
        for seed in run.seeds:
            for n in run.objects:
                desc = (f"{label}: " if label else "") + f"{n} objects"
                desc += f", seed {seed}" if len(run.seeds) > 1 else ""
                bar, update = _progress_bar(run.steps, desc, show_progress)
                name = f"n{n}_seed{seed}"
                mps = {k: out_dir / "runs" / f"{name}_cycle{k}.mps" for k in export_mps or ()}
                try:
                    runs.append(simulate(scenario, n, seed, backend=backend, progress=update, export_mps=mps))
                finally:
                    bar.close()
    except KeyboardInterrupt:
        # keep what is finished: the outputs of the runs done (each file whole), no figures
        if runs:
            write_outputs(runs, scenario, out_dir, setpoints)
        total = len(run.seeds) * len(run.objects)
        raise ExperimentInterrupted(
            f"{len(runs)} of {total} runs finished" + (f", their outputs written to {out_dir}" if runs else ""),
            [run_summary(r, scenario) for r in runs],
        ) from None
    doc = write_outputs(runs, scenario, out_dir, setpoints)
    if figures:
        from . import plots

        plots.write_figures(out_dir, snapshot_step=snapshot_step, animate=animate)
    return {**doc, "summaries": [run_summary(r, scenario) for r in runs]}


def run_modes(
    scenario: Scenario,
    modes,
    out_dir,
    backend: str = "rust",
    show_progress: bool = True,
    figures: bool = True,
    **options,
) -> list[dict]:
    """:func:`run_experiment` once per mode of ``modes`` (the scenario's own mode when one), each
    in ``out_dir/<mode>`` when there are several (else in ``out_dir``); then ``summary.md`` and
    ``summary.json`` (:func:`~camcoord_rs.summary.write_summary`) and, with ``figures`` and several
    modes, ``modes.png`` (metric (52) per mode) in ``out_dir``. Returns the summary rows, each
    with its ``mode``. ``options`` go to :func:`run_experiment`."""
    from .policy import MODES
    from .summary import write_summary

    modes = list(dict.fromkeys(modes or [scenario.planner.mode]))
    bad = [m for m in modes if m not in MODES]
    if bad:
        raise ValueError(f"modes: must be among {MODES}, got {bad}")
    out_dir = Path(out_dir)
    rows, series = [], {}
    for mode in modes:
        sc = scenario.with_changes({"planner": {"mode": mode}})
        folder = out_dir / mode if len(modes) > 1 else out_dir
        try:
            doc = run_experiment(
                sc,
                folder,
                backend=backend,
                show_progress=show_progress,
                figures=figures,
                label=f"{mode} mode" if len(modes) > 1 else "",
                **options,
            )
        except ExperimentInterrupted as stop:
            # the summary of every finished run, those of this mode's included
            rows += [{"mode": mode, **r} for r in stop.summaries]
            if not rows:
                raise
            write_summary(rows, out_dir)
            total = len(modes) * len(scenario.run.seeds) * len(scenario.run.objects)
            raise ExperimentInterrupted(
                f"{len(rows)} of {total} runs finished, their outputs and summary.md written to {out_dir}", rows
            ) from None
        rows += [{"mode": mode, **r} for r in doc["summaries"]]
        series[mode] = doc["runs"]
    write_summary(rows, out_dir)
    if figures and len(modes) > 1:
        from .plots import modes_figure

        modes_figure(series, out_dir / "modes.png", TRACKED)
    return rows
