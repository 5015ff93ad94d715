"""Sweeps: a grid of independent closed-loop runs on a Dask cluster, kept in one tidy table
(``camcoord sweep``; docs/sweeps.md).

A *cell* is one run of :func:`~camcoord_rs.experiment.simulate`: one row kind (``paper``,
``improved``, or ``clairvoyant``: the improved mode planning on the true future positions), one
object count, one seed and one value of every ``--set`` axis, resolved into a complete scenario.
The cell is named by the hash of that scenario (:func:`scenario_hash`) and its metric window.

Every finished cell is written at once, by the process that runs the sweep, as one row of
``OUT/results.parquet`` (its settings, the scenario's hash and text, the package version, the
summary of :func:`~camcoord_rs.summary.run_summary` and the visit statistics of
:func:`~camcoord_rs.experiment.run_visits`) and its per-step series as
``OUT/series/<scenario_hash>.parquet``. Both are written whole or not at all
(:mod:`camcoord_rs.files`), the series first, so a row always has its series. Rerunning a sweep
into the same folder runs only the cells the table lacks; a worker that dies costs its cell a
rerun elsewhere (the scheduler's), and the cell lands once because the table is keyed by it.

Needs the ``sweep`` extra (dask, distributed, pyarrow): ``pip install "camcoord_rs[sweep]"``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import itertools
import json
import os
import sys
import time
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .files import read_toml, replaced_on_success, write_text
from .policy import MODES
from .scenario import Scenario, ScenarioError, apply_overrides, load_scenario, paper_scenario_path, split_override
from .starts import usable_cores
from .summary import run_summary, window_start

#: Row kinds and the scenario settings each stands for: the planner modes (planning on the
#: filters, even when the scenario says ``planner.clairvoyant``: a row is what its label says),
#: and the clairvoyant improved mode (a diagnostic bound).
ROW_SETTINGS: dict[str, dict[str, Any]] = {
    **{mode: {"mode": mode, "clairvoyant": False} for mode in MODES},
    "clairvoyant": {"mode": "improved", "clairvoyant": True},
}
SWEEP_MODES = tuple(ROW_SETTINGS)

#: Scenario keys every row of the table shows, besides the sweep's own axes.
SETTING_COLUMNS = (
    "run.steps",
    "run.dt",
    "run.horizon",
    "run.execute",
    "planner.realtime",
    "planner.clairvoyant",
    "solver.name",
    "solver.time_limit",
    "solver.work_limit",
)

#: Seconds to wait for a ``--scheduler`` to answer.
CONNECT_TIMEOUT = 20.0
RESULTS = "results.parquet"
SERIES = "series"
_EXTRA_HINT = 'camcoord sweep needs the sweep extra: pip install "camcoord_rs[sweep]"'


class MissingExtra(ImportError):
    """A module of the ``sweep`` extra is not installed; the message says how to install it."""


def _require(module: str):
    """Import ``module`` of the sweep extra, or say how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(f"{_EXTRA_HINT} (no module {module!r})") from None


def check_extra(scheduler: str | None = None) -> None:
    """Raise :class:`MissingExtra` unless what a sweep on ``scheduler`` needs is installed
    (pyarrow, and dask's distributed unless ``"inline"``)."""
    for module in ("pyarrow.parquet", *(() if scheduler == "inline" else ("distributed",))):
        _require(module)


def scenario_hash(scenario: Scenario) -> str:
    """16 hex digits naming a resolved scenario: the SHA-256 of its every key and value."""
    return _hash_of(scenario.model_dump_json())


def _hash_of(scenario_json: str) -> str:
    return hashlib.sha256(scenario_json.encode()).hexdigest()[:16]


def _setting(tables: dict, key: str) -> Any:
    """The value of a dotted scenario key in a resolved scenario's ``tables``, as a table column
    holds it (lists and tables as JSON text)."""
    value: Any = tables
    for part in key.split("."):
        value = value[part]
    return json.dumps(value) if isinstance(value, list | dict) else value


@dataclass(frozen=True)
class Cell:
    """One closed-loop run of a sweep.

    Attributes
    ----------
    mode : str
        Row kind, one of :data:`SWEEP_MODES`.
    objects, seed : int
        Object count and seed.
    axes : tuple of str
        The sweep's ``--set`` keys, shown as columns.
    scenario : Scenario
        The resolved scenario of this run alone (``run.objects = [objects]``,
        ``run.seeds = [seed]``, the row kind's planner settings, every axis's value).
    first : int
        First step (1-based) of the metric window.
    name : str
        What the cell stands for in a study (its row's name), shown in its label; not part of
        its key: two rows with the same scenario are one run.
    """

    mode: str
    objects: int
    seed: int
    axes: tuple[str, ...]
    scenario: Scenario = field(repr=False)
    first: int
    name: str = ""

    @functools.cached_property
    def _json(self) -> str:
        return self.scenario.model_dump_json()

    @functools.cached_property
    def hash(self) -> str:
        """:func:`scenario_hash` of the cell's scenario (computed once: every lookup uses it)."""
        return _hash_of(self._json)

    @functools.cached_property
    def _tables(self) -> dict:
        return json.loads(self._json)

    @property
    def key(self) -> tuple[str, int]:
        """What identifies the cell in the table: its scenario's hash and metric window."""
        return (self.hash, self.first)

    def settings(self) -> dict[str, Any]:
        """The columns that say what the cell ran."""
        keys = dict.fromkeys((*SETTING_COLUMNS, *self.axes))
        return {
            "mode": self.mode,
            "objects": self.objects,
            "seed": self.seed,
            "first": self.first,
            **{k: _setting(self._tables, k) for k in keys},
        }

    def label(self) -> str:
        if self.name:
            return f"{self.name}, {self.objects} objects, seed {self.seed}"
        axes = "".join(f", {k}={_setting(self._tables, k)}" for k in self.axes)
        return f"{self.mode}, {self.objects} objects, seed {self.seed}{axes}"


def row_kind(scenario: Scenario) -> str:
    """The row kind a scenario plans as: its ``planner.mode``, or ``clairvoyant`` for the
    improved mode on the true future positions."""
    if scenario.planner.clairvoyant and scenario.planner.mode == "improved":
        return "clairvoyant"
    return scenario.planner.mode


def parse_axis(text: str) -> tuple[str, list]:
    """``"section.key=V1,V2,..."`` as the key and its values (each a TOML value, as ``--set``
    takes it: ``solver.work_limit=40,80``, ``cameras.fov=[0.3,0.3],[0.2,0.2]``, bare words are
    strings: ``solver.name=highs,glpk``)."""
    key, raw = split_override(text, "section.key=value[,value...]")
    try:
        values = tomllib.loads(f"v = [{raw}]")["v"]
    except tomllib.TOMLDecodeError:
        values = [v.strip() for v in raw.split(",")]
    if not values or any(v == "" for v in values):
        raise ScenarioError(f"--set {text!r}: no value for {key}")
    return key, values


def _toml_value(value: Any) -> str:
    import tomli_w

    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


@dataclass
class Grid:
    """What a sweep runs: every combination of ``modes`` × ``axes`` values × ``objects`` ×
    ``seeds`` on ``scenario``.

    Attributes
    ----------
    scenario : Scenario
        The base scenario (its ``run.objects`` and ``run.seeds`` are replaced by the grid's).
    objects, seeds : list of int
        Object counts and seeds.
    modes : list of str
        Row kinds, among :data:`SWEEP_MODES`.
    axes : dict of str to list
        Dotted scenario key → the values it takes (``--set KEY=V1,V2``).
    first : int or None
        First step of the metric window; None: the end of each run's first fifth
        (:func:`~camcoord_rs.summary.window_start`, as ``camcoord experiment`` takes it).
    """

    scenario: Scenario
    objects: list[int]
    seeds: list[int]
    modes: list[str]
    axes: dict[str, list] = field(default_factory=dict)
    first: int | None = None

    def cells(self) -> list[Cell]:
        """Every cell, in the order modes, axes, objects, seeds; each validated, errors naming it."""
        bad = [m for m in self.modes if m not in ROW_SETTINGS]
        if bad:
            raise ValueError(f"modes: must be among {SWEEP_MODES}, got {bad}")
        for name, given in (("objects", self.objects), ("seeds", self.seeds), ("modes", self.modes)):
            if not given:
                raise ValueError(f"{name}: the grid needs at least one")
        keys = list(self.axes)
        out: dict[tuple[str, int], Cell] = {}
        for mode in self.modes:
            for values in itertools.product(*(self.axes[k] for k in keys)):
                sets = [f"{k}={_toml_value(v)}" for k, v in zip(keys, values)]
                try:
                    base = apply_overrides(self.scenario, sets)
                    base = base.with_changes({"planner": ROW_SETTINGS[mode]})
                except ScenarioError as exc:
                    where = ", ".join(sets) or "the base scenario"
                    raise ScenarioError(f"sweep cell {mode}, {where}: {exc}") from None
                steps = base.run.steps
                first = window_start(steps) if self.first is None else self.first
                if not 1 <= first <= steps:
                    raise ValueError(f"first: the metric window must start in [1, {steps}] (run.steps), got {first}")
                for n in self.objects:
                    for seed in self.seeds:
                        sc = base.with_changes({"run": {"objects": [int(n)], "seeds": [int(seed)]}})
                        cell = Cell(mode, int(n), int(seed), tuple(keys), sc, first)
                        out.setdefault(cell.key, cell)  # a value given twice is one cell
        return list(out.values())


_GRID_KEYS = {"scenario", "objects", "seeds", "modes", "first", "set"}


def load_grid(path) -> dict[str, Any]:
    """A grid file (TOML)::

        scenario = "rig.toml"        # optional, relative to this file (default: the paper's)
        objects = [5, 10, 20]
        seeds = 4                    # seeds 0..3, or a list
        modes = ["paper", "improved"]
        first = 200                  # optional: first step of the metric window
        [set]                        # scenario keys and the values each takes (one value: fixed)
        "run.steps" = [1000]
        "solver.work_limit" = [40, 80]

    Returns its keys (``scenario`` as a path, ``set`` as a dict of lists) for the command line to
    complete."""
    path = Path(path)
    data = read_toml(path, "grid")
    unknown = set(data) - _GRID_KEYS
    if unknown:
        raise ValueError(f"grid: unknown key(s) {sorted(unknown)} in {path} (known: {sorted(_GRID_KEYS)})")
    if "scenario" in data:
        data["scenario"] = str(path.parent / data["scenario"])
    if isinstance(data.get("seeds"), int):
        data["seeds"] = list(range(data["seeds"]))
    for key in ("objects", "seeds", "modes"):
        if key in data and not isinstance(data[key], list):
            raise ValueError(f"grid: {key} in {path} must be a list, got {data[key]!r}")
    axes = data.get("set", {})
    if not isinstance(axes, dict) or any(not isinstance(v, list) or not v for v in axes.values()):
        raise ValueError(f"grid: [set] in {path} maps each key to a non-empty list of values")
    return data


def _flat_visits(run, scenario: Scenario, first: int) -> dict[str, Any]:
    """The scalar visit statistics of :func:`~camcoord_rs.experiment.run_visits` (the hit rate of
    the looks at predicted means as ``hit_rate_at_mean``; the per-uncertainty bins stay in the
    series' run)."""
    from .experiment import run_visits

    v = run_visits(run, scenario, first)
    keys = (
        "visits_per_cycle",
        "sighting_gap_p90",
        "revisit_period",
        "visits_needed_per_cycle",
        "planned_looks",
        "planned_hit_rate",
        "unplanned_sightings",
    )
    return {**{k: v[k] for k in keys}, "hit_rate_at_mean": v["looks_at_mean"]["planned_hit_rate"]}


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def run_cell(cell: Cell) -> dict[str, Any]:
    """Run one cell (on whichever worker): its row's metrics and its per-step series."""
    from .experiment import simulate

    start = time.perf_counter()
    run = simulate(cell.scenario, cell.objects, cell.seed)
    summary = run_summary(run, cell.scenario, cell.first)
    metrics = {k: v for k, v in summary.items() if k not in ("objects", "seed")}
    return {
        "metrics": {**metrics, **_flat_visits(run, cell.scenario, cell.first)},
        "series": run.series,
        "worker": _worker_name(),
        "run_time": time.perf_counter() - start,
    }


def _package_version() -> str:
    from . import __version__

    return __version__


class ResultsTable:
    """``OUT/results.parquet``: one row per finished cell, rewritten whole (under a temporary
    name, then renamed) each time a cell lands; ``csv`` also keeps ``OUT/results.csv``."""

    def __init__(self, out_dir, csv: bool = False):
        self.pq = _require("pyarrow.parquet")
        self.pa = _require("pyarrow")
        self.out_dir = Path(out_dir)
        self.path = self.out_dir / RESULTS
        self.csv = csv
        self.rows: dict[tuple[str, int], dict] = {}
        if self.path.exists():
            try:
                rows = self.pq.read_table(self.path).to_pylist()
            except Exception as exc:  # a file that is not this table: refuse to write over it
                raise ValueError(f"{self.path}: not a results table ({exc}); move it or choose another --out") from None
            for row in rows:
                self.rows[(row["scenario_hash"], row["first"])] = row

    def __contains__(self, key: tuple[str, int]) -> bool:
        return key in self.rows

    def add(self, cell: Cell, result: dict[str, Any]) -> dict:
        """Write the cell's series file, then the table with its row added; returns the row."""
        series_rel = f"{SERIES}/{cell.hash}.parquet"
        (self.out_dir / SERIES).mkdir(parents=True, exist_ok=True)
        with replaced_on_success(self.out_dir / series_rel) as tmp:
            self.pq.write_table(self.pa.Table.from_pydict(result["series"]), tmp)
        row = {
            **cell.settings(),
            "scenario_hash": cell.hash,
            "version": _package_version(),
            **result["metrics"],
            "worker": result["worker"],
            "run_time": result["run_time"],
            "series": series_rel,
            "scenario": cell.scenario.to_toml(),
        }
        self.rows[cell.key] = row
        self.write()
        return row

    def table(self):
        rows = list(self.rows.values())
        columns = list(dict.fromkeys(k for r in rows for k in r))
        # every row has every column (null where a cell lacks it): pyarrow goes by the first row
        return self.pa.Table.from_pylist([{k: r.get(k) for k in columns} for r in rows])

    def write(self) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        table = self.table()
        with replaced_on_success(self.path) as tmp:
            self.pq.write_table(table, tmp)
        if self.csv:
            csv = _require("pyarrow.csv")
            with replaced_on_success(self.out_dir / "results.csv") as tmp:
                csv.write_csv(table.drop_columns(["scenario"]), tmp)


@contextlib.contextmanager
def _only_writer(out_dir: Path) -> Iterator[None]:
    """Hold ``out_dir/.lock`` while a sweep writes the folder: a second sweep into it at the
    same time would rewrite the table without the first one's rows, so it is refused."""
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # no advisory locks on this platform (Windows): one sweep per folder is the user's to keep
        yield
        return
    with open(out_dir / ".lock", "a+") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.seek(0)
            holder = lock.read().strip() or "?"
            raise ValueError(
                f"{out_dir}: another sweep is writing to it (process {holder}); wait for it to end or "
                "choose another --out"
            ) from None
        lock.seek(0)
        lock.truncate()
        lock.write(str(os.getpid()))
        lock.flush()
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


class SweepInterrupted(KeyboardInterrupt):
    """A Ctrl-C during a sweep, raised once the cluster is shut down; every cell finished before
    it is in the table."""


@dataclass
class SweepResult:
    """What a sweep left: ``rows`` of its finished cells (in the order of the cells), how many ran
    now, how many the table already had, the ``failures`` (cell label, error text), and the
    whole table by cell key (:attr:`Cell.key`)."""

    rows: list[dict]
    ran: int
    skipped: int
    failures: list[tuple[str, str]]
    table: dict[tuple[str, int], dict]


class _InlineRunner:
    """Cells one after another in this process (``scheduler="inline"``: a debugger reaches the
    cell's code; nothing to start)."""

    def __init__(self):
        self.workers = 1
        self.left = 0

    def results(self, cells: list[Cell]) -> Iterator[tuple[Cell, dict | None, str | None]]:
        self.left = len(cells)
        for cell in cells:
            result: dict | None = None
            error: str | None = None
            try:
                result = run_cell(cell)
            except Exception as exc:
                error = f"{type(exc).__name__}: {exc}"
            self.left -= 1
            yield cell, result, error

    def running(self) -> int:
        return min(self.left, 1)

    def close(self) -> None:
        pass


class _DaskRunner:
    """Cells as tasks of a Dask cluster: ``client`` if given, else one on ``scheduler``
    (``tcp://HOST:PORT``), else a ``LocalCluster`` of ``workers`` processes (one per core) of one
    thread each."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, client=None):
        distributed = _require("distributed")
        self.cluster = None
        self.own_client = client is None
        if client is None:
            if scheduler is None:
                import logging

                self.cluster = distributed.LocalCluster(
                    n_workers=workers or usable_cores(),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.ERROR,
                )
                client = distributed.Client(self.cluster)
            else:
                try:
                    client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
                except OSError as exc:
                    raise ValueError(f"scheduler: cannot reach {scheduler!r}: {exc}") from None
        self.client = client
        self.distributed = distributed
        self.futures: dict = {}
        versions = set(client.run(_package_version).values())
        if versions - {_package_version()}:
            self.close()  # the cluster or client this runner started goes with it
            raise ValueError(
                f"scheduler: its workers run camcoord_rs {sorted(versions)}, this process "
                f"{_package_version()}: install the same version on every worker"
            )
        self.workers = len(client.scheduler_info().get("workers", {}))

    def results(self, cells: list[Cell]) -> Iterator[tuple[Cell, dict | None, str | None]]:
        # the key names the cell: a resubmitted cell (a second sweep on one cluster) is one task
        self.futures = {
            self.client.submit(run_cell, c, key=f"camcoord-cell-{c.hash}-{c.first}", pure=False): c for c in cells
        }
        for future in self.distributed.as_completed(list(self.futures)):
            cell = self.futures.pop(future)
            if future.status == "finished":
                yield cell, future.result(), None
            else:
                exc = future.exception()
                yield cell, None, f"{type(exc).__name__}: {exc}"
            future.release()

    def running(self) -> int:
        keys = {f.key for f in self.futures}
        return sum(k in keys for tasks in self.client.processing().values() for k in tasks)

    def close(self) -> None:
        if self.futures:
            self.client.cancel(list(self.futures))
            self.futures = {}
        if self.own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def run_sweep(
    grid: Grid | list[Cell],
    out_dir,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client=None,
    csv: bool = False,
    show_progress: bool = True,
    on_cell: Callable[[dict, int, int], None] | None = None,
    describe: Callable[[dict], str] | None = None,
) -> SweepResult:
    """Run every cell of ``grid`` that ``out_dir/results.parquet`` lacks and add each to it as
    it finishes.

    Parameters
    ----------
    grid : Grid or list of Cell
        The cells to run (cells with the same key run once).
    out_dir : path
        The sweep's folder: ``results.parquet`` (and ``results.csv`` with ``csv``), ``series/``.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler (its workers need this camcoord_rs
        version); ``"inline"``: the cells one after another in this process; None: a
        ``LocalCluster`` of ``workers`` processes (default one per core), closed at the end.
    client : distributed.Client, optional
        An existing client to submit to instead (left open).
    show_progress : bool
        A bar of cells done, running and failed, and a line per finished cell (stderr).
    on_cell : callable, optional
        ``on_cell(row, done, total)`` after each cell lands.
    describe : callable, optional
        ``describe(row)``: the line shown for a finished cell, after its label.

    Raises
    ------
    SweepInterrupted
        On Ctrl-C, after the cluster is shut down; the finished cells are in the table.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers: must be at least 1, got {workers}")
    cells = grid.cells() if isinstance(grid, Grid) else list(grid)
    out_dir = Path(out_dir)
    with _only_writer(out_dir):
        table = ResultsTable(out_dir, csv=csv)
        first_of: dict[tuple[str, int], Cell] = {}
        for c in cells:
            first_of.setdefault(c.key, c)
        distinct = list(first_of.values())
        todo = [c for c in distinct if c.key not in table]
        skipped = len(distinct) - len(todo)
        cells_total = len(distinct)
        failures: list[tuple[str, str]] = []
        ran = 0
        if not todo and show_progress:
            print(f"all {cells_total} cells are in {table.path} already: nothing to run", file=sys.stderr)
        if todo:
            from tqdm import tqdm

            runner: _InlineRunner | _DaskRunner = (
                _InlineRunner() if scheduler == "inline" and client is None else _DaskRunner(scheduler, workers, client)
            )
            bar = tqdm(
                total=cells_total,
                initial=skipped,
                desc="cells",
                unit="cell",
                disable=not show_progress,
                dynamic_ncols=True,
            )
            bar.set_postfix({"running": min(runner.workers, len(todo)), "failed": 0})
            try:
                for cell, result, error in runner.results(todo):
                    if result is None:
                        failures.append((cell.label(), str(error)))
                        bar.write(f"failed: {cell.label()}: {error}", file=sys.stderr)
                    else:
                        row = table.add(cell, result)
                        ran += 1
                        if show_progress:
                            bar.write(f"{cell.label()}: {(describe or _cell_line)(row)}", file=sys.stderr)
                        if on_cell:
                            on_cell(row, skipped + ran, cells_total)
                    bar.update(1)
                    bar.set_postfix({"running": runner.running(), "failed": len(failures)})
            except KeyboardInterrupt:
                # raised once the `finally` below has shut the cluster down
                raise SweepInterrupted(
                    f"{skipped + ran} of {cells_total} cells finished, kept in {table.path}; "
                    "rerun the same command to run the rest"
                ) from None
            finally:
                bar.close()
                runner.close()
        if failures:
            write_text(out_dir / "failures.json", json.dumps([{"cell": c, "error": e} for c, e in failures], indent=1))
        else:  # what an earlier run left to retry has run now
            (out_dir / "failures.json").unlink(missing_ok=True)
        rows = [table.rows[c.key] for c in cells if c.key in table]
        return SweepResult(rows, ran, skipped, failures, dict(table.rows))


def completed(grid: Grid | list[Cell], out_dir, who: str, **options) -> tuple[list[Cell], dict]:
    """:func:`run_sweep` (``options`` as it takes them) for a command that needs every cell:
    the cells and their rows by :attr:`Cell.key` (without the scenario text); a
    ``RuntimeError`` naming ``who`` and the failed cells when any failed."""
    cells = grid.cells() if isinstance(grid, Grid) else list(grid)
    result = run_sweep(cells, out_dir, **options)  # the cells resolved once, here
    if result.failures:
        failed = "; ".join(f"{cell}: {error}" for cell, error in result.failures)
        raise RuntimeError(f"{who}: {len(result.failures)} runs failed ({failed}); rerun to retry them")
    rows = {key: {k: v for k, v in row.items() if k != "scenario"} for key, row in result.table.items()}
    return cells, rows


def _cell_line(row: dict) -> str:
    within = row["cycles_within_budget"]
    budget = "" if within is None else f", {within}/{row['cycles']} cycles within budget"
    return (
        f"{100 * row['tracked_objects']:.1f} % of object-steps tracked, "
        f"p95 max λ_max {row['metric']:.4g}{budget} ({row['run_time']:.1f} s on {row['worker']})"
    )


def _by(rows: list[dict], keys) -> dict[tuple, list[dict]]:
    """``rows`` grouped by their values of ``keys``, in the order the groups first appear."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    return groups


def sweep_table(rows: list[dict], axes=()) -> str:
    """Markdown table: per row kind, axis values and object count, the seeds' medians."""
    import numpy as np

    groups = _by(rows, ("mode", *axes, "objects"))
    head = ["mode", *axes, "objects", "seeds", "object-steps tracked", "p95 of max λ_max", "tracked", "sightings"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * (len(axes) + 1) + "---:|" * 4 + "---|---:|"]
    for key, rs in groups.items():
        share = float(np.median([r["tracked_objects"] for r in rs]))
        metric = float(np.median([r["metric"] for r in rs]))
        tracked = sum(bool(r["tracked"]) for r in rs)
        sightings = float(np.median([r["sightings"] for r in rs]))
        cells = [*map(str, key), str(len(rs)), f"{100 * share:.1f} %", f"{metric:.3g}"]
        cells += [f"{tracked} of {len(rs)}", f"{sightings:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sweep_figure(rows: list[dict], path, axes=()) -> Path:
    """The share of object-steps tracked against the object count: a line per row kind and
    combination of ``axes`` values (the median over seeds), a dot per seed."""
    import numpy as np

    from .plots import _pyplot, finish

    plt = _pyplot()
    groups = _by(rows, ("mode", *axes))
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    for key, rs in groups.items():
        counts = sorted({r["objects"] for r in rs})
        median = [100 * float(np.median([r["tracked_objects"] for r in rs if r["objects"] == n])) for n in counts]
        label = ", ".join([key[0], *(f"{k}={v}" for k, v in zip(axes, key[1:]))])
        (line,) = ax.plot(counts, median, "o-", label=label)
        ax.plot(
            [r["objects"] for r in rs], [100 * r["tracked_objects"] for r in rs], ".", color=line.get_color(), alpha=0.4
        )
    ax.set_xlabel("objects")
    ax.set_ylabel("object-steps tracked (%), median over seeds")
    ax.set_ylim(top=100.5)
    ax.set_title("Sweep: how much of the time each object is tracked")
    return finish(fig, ax, Path(path))


def build_grid(
    grid_file: str | None = None,
    *,
    scenario_file: str | None = None,
    objects: list[int] | None = None,
    seeds: list[int] | None = None,
    modes: list[str] | None = None,
    sets: list[str] = (),  # type: ignore[assignment]
    first: int | None = None,
) -> Grid:
    """A :class:`Grid` from a grid file (:func:`load_grid`) and command-line pieces, which win
    over the file's: ``sets`` as ``KEY=V1,V2,...`` (:func:`parse_axis`; a key with one value is a
    fixed setting, shown as a column all the same). Without either, the object counts and seeds
    are the scenario's ``run.objects`` and ``run.seeds`` and the mode its ``planner.mode``."""
    data = load_grid(grid_file) if grid_file else {}
    scenario = load_scenario(scenario_file or data.get("scenario") or paper_scenario_path())
    axes: dict[str, list] = dict(data.get("set", {}))
    given: set[str] = set()
    for text in sets:
        key, values = parse_axis(text)
        if key in given:
            raise ScenarioError(f"--set {key}: given twice; list its values once: {key}=V1,V2,...")
        given.add(key)
        axes[key] = values
    return Grid(
        scenario,
        [int(n) for n in objects or data.get("objects") or scenario.run.objects],
        [int(s) for s in (seeds if seeds is not None else data.get("seeds", scenario.run.seeds))],
        list(modes or data.get("modes") or [scenario.planner.mode]),
        axes,
        first if first is not None else data.get("first"),
    )
