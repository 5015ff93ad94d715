"""A run's summary and an experiment's verdict (summary.py), several modes in one experiment, and
paired studies (study.py): what they compute, pinned against hand-computed values."""

import json

import numpy as np
import pytest

from camcoord_rs.cli import main
from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import Scenario
from camcoord_rs.study import load_study, paired, run_study, shipped_studies, study_table
from camcoord_rs.summary import cycle_budget, run_summary, verdict_lines, verdict_table, window_start
from camcoord_rs.sweep import SweepInterrupted


def row(mode, n, seed, metric, share=0.99, within=10, cycles=10):
    return {
        "mode": mode,
        "objects": n,
        "seed": seed,
        "metric": metric,
        "tracked": metric <= 10,
        "tracked_objects": share,
        "tracked_steps": 0.5,
        "cycles": cycles,
        "cycles_within_budget": within,
    }


def test_the_metric_window_leaves_out_the_first_fifth():
    assert (window_start(1000), window_start(500), window_start(3)) == (200, 100, 1)


def test_a_cycles_budget_is_the_executed_steps_in_real_time_the_time_limit_else_none_with_a_work_limit():
    assert cycle_budget(Scenario(planner={"realtime": True})) == pytest.approx(15 * 0.02)
    assert cycle_budget(Scenario(planner={"realtime": True, "mode": "improved"})) == pytest.approx(5 * 0.02)
    assert cycle_budget(Scenario(solver={"time_limit": 2.5})) == 2.5
    assert cycle_budget(Scenario(planner={"realtime": True}, solver={"work_limit": 10})) is None


def test_a_runs_summary_is_its_window_and_its_cycles():
    sc = Scenario(run={"steps": 40}, planner={"mode": "improved", "realtime": True}, solver={"work_limit": 3})
    run = simulate(sc, 3, seed=1)
    s = run_summary(run, sc)
    lam = np.asarray(run.series["max_lambda_max"][7:])  # window from step 8 = 40 // 5
    assert s["metric"] == pytest.approx(np.percentile(lam, 95))
    assert s["tracked"] == (s["metric"] <= 10)
    assert s["tracked_steps"] == pytest.approx(np.mean(lam <= 10))
    assert s["cycles"] == 8 and s["budget"] is None and s["cycles_within_budget"] is None
    assert s["sightings"] == sum(run.series["in_view"])
    timed = Scenario(run={"steps": 20}, planner={"realtime": True})
    t = run_summary(simulate(timed, 2, seed=0), timed, first=1)
    assert t["budget"] == pytest.approx(0.3) and 0 <= t["cycles_within_budget"] <= t["cycles"] == 2


def test_the_verdict_table_pools_seeds_and_says_which_counts_each_mode_keeps():
    rows = [
        row("paper", 5, 0, 3.0),
        row("paper", 5, 1, 30.0, within=9),
        row("improved", 5, 0, 1.0),
        row("paper", 20, 0, 900.0),
        row("improved", 20, 0, 8.0, within=None),
    ]
    table = verdict_table(rows)
    lines = table.splitlines()
    assert lines[2] == "| 5 | paper | 99.0 % | 16.5 | 1 of 2 seeds | 19 / 20 |"  # medians over the two seeds
    assert lines[3] == "| 5 | improved | 99.0 % | 1 | yes | 10 / 10 |"
    assert lines[5] == "| 20 | improved | 99.0 % | 8 | yes | n/a (work limit) |"
    sentences = verdict_lines(rows)
    assert sentences[0].startswith("paper mode keeps none of 5, 20 objects tracked")
    assert sentences[1].startswith("improved mode keeps every object count tracked (5, 20)")
    assert verdict_lines([row("paper", 5, 0, 1.0), row("paper", 20, 0, 50.0)])[0].startswith(
        "paper mode keeps 5 objects tracked, not 20"
    )
    assert len(sentences) == 2  # no cycle failed
    failed = verdict_lines(
        [{**row("paper", 5, 0, 1.0), "failed_cycles": 2}, {**row("paper", 5, 1, 1.0), "failed_cycles": 1}]
    )
    assert failed[1] == (
        "paper mode: 3 planning cycles failed and braked instead (their causes are the status column of cycles.csv)."
    )


def test_an_experiment_of_two_modes_writes_each_and_ends_with_the_verdict(tmp_path, capsys):
    out = tmp_path / "both"
    assert (
        main(
            [
                "experiment",
                "--modes",
                "paper",
                "improved",
                "--objects",
                "2",
                "--steps",
                "20",
                "--work-limit",
                "3",
                "--realtime",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "| objects | mode | object-steps tracked | p95 of max λ_max | tracked | cycles within budget |" in text
    assert "paper mode keeps" in text and "improved mode keeps" in text and str(out / "modes.png") in text
    for mode in ("paper", "improved"):
        assert json.loads((out / mode / "metrics.json").read_text())["objects"] == 2
        assert (out / mode / "fig6_max_lambda_max.png").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert [r["mode"] for r in summary["rows"]] == ["paper", "improved"]
    assert (out / "summary.md").read_text().startswith("| objects | mode |") and (out / "modes.png").exists()
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "--mode", "paper", "--modes", "improved", "--out", str(tmp_path), "--quiet"])
    assert exc.value.code == 2


def _study_file(tmp_path, rows):
    path = tmp_path / "tiny.toml"
    path.write_text(
        'description = "a tiny study"\nobjects = [2]\nseeds = 2\nfirst = 5\n'
        '[base]\n"run.steps" = 20\n"planner.mode" = "improved"\n"solver.work_limit" = 3\n' + rows
    )
    return path


def test_a_study_runs_each_cell_once_and_pairs_rows_by_seed(tmp_path):
    path = _study_file(
        tmp_path,
        '[[rows]]\nname = "defaults"\n[[rows]]\nname = "paper"\nset = { "planner.mode" = "paper" }\n'
        '[[rows]]\nname = "the defaults again"\nset = { "planner.mode" = "improved" }\n',
    )
    study = load_study(str(path))
    assert study["rows"] == ["defaults", "paper", "the defaults again"] and study["seeds"] == [0, 1]
    assert study["first"] == 5 and study["scenarios"]["paper"].planner.mode == "paper"
    assert study["keys"] == ["run.steps", "planner.mode", "solver.work_limit"]

    def stop_after_three(row, done, total):
        new.append((done, total))
        if done == 3:
            raise KeyboardInterrupt

    new: list = []
    with pytest.raises(SweepInterrupted, match="3 of 4 cells finished"):
        run_study(study, tmp_path / "out", scheduler="inline", on_cell=stop_after_three)
    # a row with the same scenario as another is the same runs: 4 cells, not 6
    assert new == [(1, 4), (2, 4), (3, 4)]
    new = []
    cells = run_study(study, tmp_path / "out", scheduler="inline", on_cell=lambda r, done, total: new.append(done))
    assert new == [4] and len(cells) == 6
    assert [(c["row"], c["seed"]) for c in cells] == [(r, s) for r in study["rows"] for s in (0, 1)]
    assert [c["mode"] for c in cells] == ["improved"] * 2 + ["paper"] * 2 + ["improved"] * 2
    assert cells[4]["scenario_hash"] == cells[0]["scenario_hash"] and cells[4]["metric"] == cells[0]["metric"]
    assert cells[2]["planner.mode"] == "paper" and cells[2]["solver.work_limit"] == 3
    again: list = []
    assert run_study(study, tmp_path / "out", scheduler="inline", on_cell=lambda *a: again.append(a)) == cells
    assert again == []
    by = {(c["row"], c["seed"]): c["tracked_steps"] for c in cells}
    d = np.array([by["paper", s] - by["defaults", s] for s in (0, 1)])
    mean, se = paired(cells, "paper", "defaults", 2)
    assert mean == pytest.approx(100 * d.mean()) and se == pytest.approx(100 * d.std(ddof=1) / np.sqrt(2))
    table = study_table(study, cells)
    assert "| defaults | 2 | 2 |" in table and f"| {mean:+.1f} ({se:.1f}) |".replace("-", "−") in table


def test_study_files_are_checked_and_the_shipped_ones_load(tmp_path):
    assert {"capacity", "levers", "rigs"} <= set(shipped_studies())
    for name in shipped_studies():
        study = load_study(name)
        assert study["rows"] and len(set(study["rows"])) == len(study["rows"])
    with pytest.raises(ValueError, match=r"row 'x': improved.late_weight: must be <= 1"):
        load_study(str(_study_file(tmp_path, '[[rows]]\nname = "x"\nset = { "improved.late_weight" = 2.0 }\n')))
    with pytest.raises(ValueError, match="row names must be unique"):
        load_study(str(_study_file(tmp_path, '[[rows]]\nname = "a"\n[[rows]]\nname = "a"\n')))
    with pytest.raises(ValueError, match="no study 'nonesuch'"):
        load_study("nonesuch")
