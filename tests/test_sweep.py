"""Sweeps (``camcoord sweep``): the grid and its cells, one tidy table that a rerun completes
without running a finished cell again, a worker killed mid-task on a real two-process
``LocalCluster`` costing a rerun and not a row, a Ctrl-C keeping the finished cells, failed
cells left out and tried again, and a work-limited cell equal to ``camcoord experiment``'s run."""

import json
import os
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

import camcoord_rs.sweep as sweep
from camcoord_rs.cli import main
from camcoord_rs.scenario import Scenario, ScenarioError
from camcoord_rs.sweep import Grid, SweepInterrupted, build_grid, parse_axis, run_sweep

#: Columns that vary with the machine and the worker, not with the cell.
TIMING = {"worker", "run_time", "median_cycle_wall_time", "max_cycle_wall_time"}


def small_grid(objects=(3, 5), seeds=(0, 1), steps=60, work_limit=10, **axes) -> Grid:
    sets = [f"run.steps={steps}", f"solver.work_limit={work_limit}"]
    sets += [f"{k.replace('__', '.')}={v}" for k, v in axes.items()]
    return build_grid(objects=list(objects), seeds=list(seeds), modes=["paper"], sets=sets)


def numbers(rows):
    """The rows by scenario hash, without the columns that depend on the worker or the load."""
    return {r["scenario_hash"]: {k: v for k, v in r.items() if k not in TIMING} for r in rows}


def read_rows(folder):
    return pq.read_table(folder / "results.parquet").to_pylist()


def test_axes_parse_as_toml_values_and_bare_words():
    assert parse_axis("solver.work_limit=40,80") == ("solver.work_limit", [40, 80])
    assert parse_axis("cameras.fov=[0.3,0.3],[0.2,0.2]") == ("cameras.fov", [[0.3, 0.3], [0.2, 0.2]])
    assert parse_axis("cameras.fov=[0.3,0.3]") == ("cameras.fov", [[0.3, 0.3]])
    assert parse_axis("solver.name=highs,glpk") == ("solver.name", ["highs", "glpk"])
    for bad, says in (("steps=4", "section.key"), ("run.steps", "expected"), ("run.steps=", "no value")):
        with pytest.raises(ScenarioError, match=says):
            parse_axis(bad)


def test_a_grid_is_every_combination_once_each_cell_its_own_scenario():
    grid = small_grid(objects=(3, 5, 5), seeds=(0, 1), **{"improved__late_weight": "0.2,0.4"})
    grid.modes = ["paper", "improved"]
    cells = grid.cells()
    # 2 modes x 2 weights x 2 distinct counts x 2 seeds; the repeated 5 is one cell
    assert len(cells) == 16 and len({c.key for c in cells}) == 16
    cell = cells[-1]
    assert list(cell.scenario.run.objects) == [cell.objects] and list(cell.scenario.run.seeds) == [cell.seed]
    assert cell.scenario.planner.mode == cell.mode == "improved" and cell.scenario.improved.late_weight == 0.4
    assert cell.first == 12  # the end of the first fifth of 60 steps, as camcoord experiment takes it
    settings = cell.settings()
    assert settings["improved.late_weight"] == 0.4 and settings["run.steps"] == 60
    clair = Grid(Scenario(), [2], [0], ["clairvoyant"]).cells()[0]
    assert clair.scenario.planner.clairvoyant and clair.scenario.planner.mode == "improved"


def test_bad_grids_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="modes: must be among"):
        Grid(Scenario(), [2], [0], ["oracle"]).cells()
    with pytest.raises(ValueError, match="seeds: the grid needs at least one"):
        Grid(Scenario(), [2], [], ["paper"]).cells()
    with pytest.raises(ScenarioError, match="given twice"):
        build_grid(sets=["run.steps=10", "run.steps=20"])
    with pytest.raises(ScenarioError, match="sweep cell paper, run.steps=0"):
        build_grid(sets=["run.steps=10,0"]).cells()
    with pytest.raises(ValueError, match="first: the metric window must start in"):
        build_grid(sets=["run.steps=10"], first=11).cells()
    bad = tmp_path / "grid.toml"
    bad.write_text("objects = [2]\nrows = 3\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['rows'\]"):
        build_grid(str(bad))
    bad.write_text('[set]\n"run.steps" = 10\n')
    with pytest.raises(ValueError, match="non-empty list"):
        build_grid(str(bad))


def test_a_grid_file_gives_the_grid_and_the_options_win(tmp_path):
    (tmp_path / "rig.toml").write_text("[run]\nsteps = 40\n")
    path = tmp_path / "grid.toml"
    path.write_text(
        'scenario = "rig.toml"\nobjects = [2, 4]\nseeds = 3\nmodes = ["improved"]\n'
        '[set]\n"solver.work_limit" = [5, 10]\n'
    )
    grid = build_grid(str(path))
    assert grid.objects == [2, 4] and grid.seeds == [0, 1, 2] and grid.modes == ["improved"]
    assert grid.scenario.run.steps == 40 and grid.axes == {"solver.work_limit": [5, 10]}
    grid = build_grid(str(path), objects=[6], sets=["solver.work_limit=7"])
    assert grid.objects == [6] and grid.axes == {"solver.work_limit": [7]}


def test_a_work_limited_cell_is_camcoord_experiments_run_to_the_digit(tmp_path, capsys):
    args = ["--objects", "3", "5", "--seeds", "1", "--work-limit", "10", "--steps", "60"]
    assert (
        main(["experiment", *args, "--modes", "improved", "--out", str(tmp_path / "ex"), "--no-figures", "--quiet"])
        == 0
    )
    assert main(["sweep", *args, "--modes", "improved", "--scheduler", "inline", "--out", str(tmp_path / "sw")]) == 0
    expected = json.loads((tmp_path / "ex" / "summary.json").read_text())["rows"]
    series = json.loads((tmp_path / "ex" / "metrics.json").read_text())["runs"]
    rows = {r["objects"]: r for r in read_rows(tmp_path / "sw")}
    assert sorted(rows) == [3, 5]
    for want in expected:
        got = rows[want["objects"]]
        for key, value in want.items():
            if key not in TIMING:
                assert got[key] == value, key
    for run in series:
        got = pq.read_table(tmp_path / "sw" / rows[run["objects"]]["series"]).to_pydict()
        for key in ("max_lambda_max", "in_view", "tracked_share", "status"):
            assert got[key] == run[key], key


def test_a_rerun_runs_only_the_cells_the_table_lacks(tmp_path):
    grid = small_grid()

    def stop_after_two(row, done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted, match="2 of 4 cells finished"):
        run_sweep(grid, tmp_path, scheduler="inline", show_progress=False, on_cell=stop_after_two)
    assert len(read_rows(tmp_path)) == 2
    assert not list(tmp_path.rglob("*.partial*"))  # nothing half-written left behind
    ran = []
    result = run_sweep(grid, tmp_path, scheduler="inline", show_progress=False, on_cell=lambda r, d, t: ran.append(r))
    assert (result.ran, result.skipped, len(ran)) == (2, 2, 2)
    assert len(read_rows(tmp_path)) == 4 and len(list((tmp_path / "series").glob("*.parquet"))) == 4
    again = run_sweep(grid, tmp_path, scheduler="inline", show_progress=False)
    assert (again.ran, again.skipped) == (0, 4)
    whole = run_sweep(grid, tmp_path / "whole", scheduler="inline", show_progress=False)
    assert numbers(result.rows) == numbers(whole.rows)


def test_failed_cells_are_reported_left_out_and_tried_again(tmp_path, monkeypatch, capsys):
    real = sweep.run_cell

    def fails_for_five(cell):
        if cell.objects == 5:
            raise RuntimeError("no solver licence")
        return real(cell)

    monkeypatch.setattr(sweep, "run_cell", fails_for_five)
    args = ["sweep", "--objects", "3", "5", "--seeds", "0", "--steps", "40", "--work-limit", "5"]
    args += ["--scheduler", "inline", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "paper, 5 objects, seed 0" in err and "RuntimeError: no solver licence" in err
    assert [r["objects"] for r in read_rows(tmp_path)] == [3]
    assert json.loads((tmp_path / "failures.json").read_text())[0]["error"] == "RuntimeError: no solver licence"
    monkeypatch.setattr(sweep, "run_cell", real)
    assert main(args) == 0
    assert "1 cells run, 1 already in the table, 0 failed" in capsys.readouterr().out
    assert sorted(r["objects"] for r in read_rows(tmp_path)) == [3, 5]
    assert not (tmp_path / "failures.json").exists()  # nothing left to retry


def test_the_table_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    grid = small_grid(objects=(3,), seeds=(0, 1))
    first = run_sweep(small_grid(objects=(3,), seeds=(0,)), tmp_path, scheduler="inline", show_progress=False)
    before = (tmp_path / "results.parquet").read_bytes()

    def disk_full(table, where, **kw):
        with open(where, "wb") as f:
            f.write(b"PAR1 half a table")
        raise OSError("No space left on device")

    monkeypatch.setattr(pq, "write_table", disk_full)
    with pytest.raises(OSError, match="No space"):
        run_sweep(grid, tmp_path, scheduler="inline", show_progress=False)
    assert (tmp_path / "results.parquet").read_bytes() == before
    assert not list(tmp_path.rglob("*.partial*"))
    monkeypatch.undo()
    assert len(read_rows(tmp_path)) == len(first.rows) == 1
    (tmp_path / "results.parquet").write_text("not a table")
    with pytest.raises(ValueError, match="not a results table"):
        run_sweep(grid, tmp_path, scheduler="inline", show_progress=False)


def test_a_second_sweep_into_a_folder_being_written_is_refused(tmp_path):
    grid = small_grid(objects=(3,), seeds=(0, 1))
    refused = []

    def start_another(row, done, total):
        with pytest.raises(ValueError, match=f"another sweep is writing to it \\(process {os.getpid()}\\)"):
            run_sweep(grid, tmp_path, scheduler="inline", show_progress=False)
        refused.append(done)

    run_sweep(grid, tmp_path, scheduler="inline", show_progress=False, on_cell=start_another)
    assert refused == [1, 2] and len(read_rows(tmp_path)) == 2
    assert run_sweep(grid, tmp_path, scheduler="inline", show_progress=False).skipped == 2  # released


def test_without_the_extra_the_command_says_what_to_install(tmp_path, monkeypatch, capsys):
    import importlib

    real = importlib.import_module

    def no_pyarrow(name, *a, **kw):
        if name.startswith("pyarrow"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *a, **kw)

    monkeypatch.setattr(importlib, "import_module", no_pyarrow)
    with pytest.raises(SystemExit) as stop:
        main(["sweep", "--objects", "2", "--steps", "20", "--work-limit", "5", "--out", str(tmp_path)])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert 'pip install "camcoord_rs[sweep]"' in err and "cells on" not in err  # said before anything else


def cells_on(client):
    """The sweep's tasks the scheduler still knows of."""
    return client.run_on_scheduler(
        lambda dask_scheduler: [k for k in dask_scheduler.tasks if "camcoord-cell" in str(k)]
    )


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def test_a_worker_killed_mid_task_costs_a_rerun_not_a_row(tmp_path, cluster):
    client = cluster
    grid = small_grid(objects=(4, 6), seeds=(0, 1, 2, 3), steps=150, work_limit=20)
    assert len(grid.cells()) == 8
    killed = {}

    def kill_a_busy_worker(row, done, total):
        if killed:
            return
        pids = client.run(os.getpid)
        for address, keys in client.processing().items():
            if keys:
                killed.update(address=address, key=keys[0])
                os.kill(pids[address], signal.SIGKILL)
                return

    result = run_sweep(grid, tmp_path / "killed", client=client, show_progress=False, on_cell=kill_a_busy_worker)
    assert killed, "no worker was busy when the first cell landed"
    rows = read_rows(tmp_path / "killed")
    assert len(rows) == 8 and len({r["scenario_hash"] for r in rows}) == 8
    assert result.ran == 8 and not result.failures
    (victim,) = [r for r in rows if killed["key"].endswith(f"{r['scenario_hash']}-{r['first']}")]
    assert victim["worker"] != killed["address"]  # it ran again, elsewhere
    assert killed["address"] not in client.scheduler_info()["workers"]
    calm = run_sweep(grid, tmp_path / "calm", scheduler="inline", show_progress=False)
    assert numbers(rows) == numbers(calm.rows)
    assert len({r["worker"] for r in rows}) >= 2


def test_the_default_local_cluster_sweep_and_its_rerun(tmp_path, capsys):
    args = ["sweep", "--objects", "3", "5", "--seeds", "0", "1", "--work-limit", "10", "--steps", "60"]
    args += ["--out", str(tmp_path), "--workers", "2", "--csv"]
    assert main(args) == 0
    out = capsys.readouterr()
    assert "4 cells run, 0 already in the table" in out.out and "on a local cluster of 2 worker processes" in out.err
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.num_rows == 4 and {"scenario_hash", "version", "tracked_objects", "sightings"} <= set(
        table.schema.names
    )
    assert (tmp_path / "results.csv").read_text().count("\n") == 5
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG" and "figure: " in out.out
    started = time.perf_counter()
    assert main(args) == 0
    assert "0 cells run, 4 already in the table" in capsys.readouterr().out
    assert time.perf_counter() - started < 10  # no cluster is started for nothing to run
    assert np.all(pq.read_table(tmp_path / "results.parquet").column("tracked").to_numpy())


def test_ctrl_c_on_a_cluster_keeps_the_finished_cells(tmp_path, cluster):
    grid = small_grid(objects=(3, 4, 5), seeds=(0, 1), steps=80, work_limit=10)

    def interrupt(row, done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted, match="2 of 6 cells finished"):
        run_sweep(grid, tmp_path, client=cluster, show_progress=False, on_cell=interrupt)
    assert len(read_rows(tmp_path)) == 2
    deadline = time.monotonic() + 10
    while cells_on(cluster) and time.monotonic() < deadline:  # the cancelled cells leave the scheduler
        time.sleep(0.1)
    assert not cells_on(cluster)
    rest = run_sweep(grid, tmp_path, client=cluster, show_progress=False)
    assert (rest.ran, rest.skipped) == (4, 2)


def test_a_sweep_runs_on_an_existing_cluster_by_its_address(tmp_path, capsys, monkeypatch):
    """A scheduler and a worker started as a user starts them (``dask scheduler``, ``dask
    worker``), reached by ``--scheduler tcp://...``; the cluster stays up after the sweep."""
    import subprocess
    import sys

    info = tmp_path / "scheduler.json"
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0", "--dashboard-address", ":0"]
            + ["--scheduler-file", str(info)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 30
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1"]
                + ["--dashboard-address", ":0"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        distributed = pytest.importorskip("distributed")
        with distributed.Client(address) as client:
            client.wait_for_workers(1, timeout=30)
        args = ["sweep", "--objects", "3", "--seeds", "0", "1", "--work-limit", "10", "--steps", "40"]
        assert main([*args, "--scheduler", address, "--out", str(tmp_path / "out"), "--quiet"]) == 0
        assert "2 cells run" in capsys.readouterr().out
        rows = read_rows(tmp_path / "out")
        assert len(rows) == 2 and all(r["worker"].startswith("tcp://") for r in rows)
        with distributed.Client(address) as client:  # left running for the next sweep
            assert len(client.scheduler_info()["workers"]) == 1
        monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 2.0)
        with pytest.raises(SystemExit) as stop:
            main([*args, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "none"), "--quiet"])
        assert stop.value.code == 2 and "cannot reach 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=30)
