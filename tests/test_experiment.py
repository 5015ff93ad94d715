"""A short end-to-end run: the output folder's files are checked for content."""

import csv
import json
import math
import tomllib

import numpy as np
import pytest

from camcoord_rs.capacity import run_capacity
from camcoord_rs.cli import main
from camcoord_rs.scenario import Scenario, load_scenario
from camcoord_rs.sim import METRIC_NAMES


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp")
    assert (
        main(
            [
                "experiment",
                "--objects",
                "2",
                "4",
                "--steps",
                "32",
                "--time-limit",
                "1",
                "--out",
                str(out),
                "--quiet",
                "--set",
                "solver.mip_rel_gap=0.01",
                "--export-mps",
                "1",
                "--snapshot-step",
                "20",
            ]
        )
        == 0
    )
    return out


def test_metrics_json_holds_every_series_per_object_count(run_dir):
    doc = json.loads((run_dir / "metrics.json").read_text())
    assert doc["objects"] == [2, 4] and doc["seeds"] == [0]
    assert [(r["objects"], r["seed"]) for r in doc["runs"]] == [(2, 0), (4, 0)]
    for key in (*METRIC_NAMES, "solve_time", "status", "in_view", "gap"):
        assert set(doc[key]) == {"2", "4"}
        assert len(doc[key]["4"]) == 32
    assert doc["step"]["2"] == list(range(1, 33))
    assert doc["time"]["2"][0] == pytest.approx(0.02)
    for series in doc["max_lambda_max"].values():
        assert series[0] > 1.0  # the first a-priori covariance is P0 = I plus process noise
        assert all(v > 0 for v in series)
    for run in doc["runs"]:
        assert all(mx >= mean - 1e-12 for mx, mean in zip(run["max_lambda_max"], run["mean_lambda_max"]))
        assert all(0 <= seen <= run["objects"] for seen in run["in_view"])
        # how often the run saw its objects, against the e·n/G tracking needs (G = 67 here)
        v = run["visits"]
        assert v["revisit_period"] == 67 and v["visits_needed_per_cycle"] == pytest.approx(15 * run["objects"] / 67)
        assert 0 <= v["visits_per_cycle"] <= run["objects"]
        # the two whole cycles of the 32 steps: never more distinct objects than were in view
        assert v["visits_per_cycle"] <= sum(run["in_view"][:30]) / 2
        # planned looks: every object-step with one is counted once, in one uncertainty bin
        assert v["planned_looks"] == sum(b["planned_looks"] for b in v["hit_rate_by_uncertainty"]) > 0
        assert 0 <= v["planned_hit_rate"] <= 1
        hits = sum(b["planned_looks"] * b["hit_rate"] for b in v["hit_rate_by_uncertainty"] if b["planned_looks"])
        assert hits == pytest.approx(v["planned_hit_rate"] * v["planned_looks"])
        # sightings are planned hits or not planned: together every object-step in view
        assert round(hits) + v["unplanned_sightings"] == sum(run["in_view"])
        # the paper mode plans on the predicted means alone: its looks at the mean are all its looks
        assert v["looks_at_mean"] == {k: v[k] for k in v["looks_at_mean"]}


def test_runs_npz_hold_planned_looks_and_each_objects_uncertainty(run_dir):
    doc = json.loads((run_dir / "metrics.json").read_text())
    traj = np.load(run_dir / "runs" / "n4_seed0.npz")
    assert traj["planned"].shape == traj["observed"].shape == traj["lambda_max"].shape == (32, 4)
    # the per-object λ_max behind metrics (51) and (52)
    assert traj["lambda_max"].max(axis=1) == pytest.approx(doc["max_lambda_max"]["4"])
    assert traj["lambda_max"].mean(axis=1) == pytest.approx(doc["mean_lambda_max"]["4"])
    assert traj["planned"].any()
    # the forecast a plan was made from is the filter's own a-priori value until a sighting (or a
    # respawn) since the plan's first step updates the filter, and a sighting only lowers it
    observed, respawned, forecast, lam = (traj[k] for k in ("observed", "respawned", "forecast_lambda", "lambda_max"))
    execute = 15
    for t in range(32):
        start = t - t % execute
        untouched = ~observed[start:t].any(axis=0) & ~respawned[start : t + 1].any(axis=0)
        np.testing.assert_allclose(forecast[t, untouched], lam[t, untouched], rtol=1e-9)
        kept = ~respawned[start : t + 1].any(axis=0)
        assert np.all(forecast[t, kept] >= lam[t, kept] * (1 - 1e-9))
    assert (forecast > lam * (1 + 1e-6)).any()  # some sightings did update within a cycle


def test_csv_matches_json(run_dir):
    doc = json.loads((run_dir / "metrics.json").read_text())
    with open(run_dir / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 64
    four = [r for r in rows if r["objects"] == "4"]
    assert [float(r["max_error"]) for r in four] == pytest.approx(doc["max_error"]["4"])
    with open(run_dir / "cycles.csv") as f:
        cycles = list(csv.DictReader(f))
    assert len(cycles) == 2 * math.ceil(32 / 15)
    starts = {f"warm_start:{name}" for name in ("previous", "greedy", "reach")}
    assert {c["source"] for c in cycles} <= {"solver", "fallback"} | starts
    assert all(float(c["solve_time"]) <= 1.0 + 0.5 for c in cycles)


def test_resolved_scenario_is_what_ran(run_dir):
    s = load_scenario(run_dir / "scenario.toml")
    assert s == Scenario(run={"objects": (2, 4), "steps": 32}, solver={"time_limit": 1.0, "mip_rel_gap": 0.01})
    assert tomllib.loads((run_dir / "scenario.toml").read_text())["solver"]["mip_rel_gap"] == 0.01


def test_trajectories_and_exported_models(run_dir):
    with np.load(run_dir / "runs" / "n4_seed0.npz") as z:
        assert z["true_pos"].shape == (32, 4, 3) and z["est_pos"].shape == (32, 4, 3)
        assert z["observed"].dtype == np.bool_ and z["camera_angles"].shape == (32, 2, 2)
        doc = json.loads((run_dir / "metrics.json").read_text())
        assert z["observed"].sum(axis=1).tolist() == doc["in_view"]["4"]
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(run_dir / "runs" / "n4_seed0_cycle1.mps"))
    assert h.getLp().num_col_ == 6 * 2 * 30 + 3 * 4 * 30


def test_figures_are_pngs(run_dir):
    for name in (
        "fig2_snapshot.png",
        "fig3_mean_rel_error.png",
        "fig4_max_error.png",
        "fig5_mean_lambda_max.png",
        "fig6_max_lambda_max.png",
        "solver.png",
    ):
        data = (run_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_plot_command_redraws_and_animates(run_dir, capsys):
    assert main(["plot", str(run_dir), "--run", "n2_seed0", "--animate", "--snapshot-step", "5"]) == 0
    assert (run_dir / "fig2_animation.gif").read_bytes()[:6] == b"GIF89a"
    with pytest.raises(SystemExit):
        main(["plot", str(run_dir), "--run", "n99_seed0"])
    with pytest.raises(SystemExit):
        main(["plot", str(run_dir), "--snapshot-step", "1000"])


def test_glpk_solver_runs_the_same_loop(tmp_path):
    assert (
        main(
            [
                "experiment",
                "--objects",
                "3",
                "--steps",
                "16",
                "--time-limit",
                "1",
                "--solver",
                "glpk",
                "--out",
                str(tmp_path),
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert len(doc["max_lambda_max"]) == 16
    assert load_scenario(tmp_path / "scenario.toml").solver.name == "glpk"


def test_report_states_measured_numbers_for_every_run(run_dir, tmp_path):
    from camcoord_rs.report import TRACKED, summarize, write_report

    out = write_report({"HiGHS": run_dir}, tmp_path / "report.md", command="camcoord experiment ...")
    text = out.read_text()
    _, rows = summarize(run_dir)
    assert {(r["objects"], r["seed"]) for r in rows} == {(2, 0), (4, 0)}
    lines = text.splitlines()
    for r in rows:
        (row,) = [ln for ln in lines if ln.startswith(f"| {r['objects']} | {r['seed']} | {r['track']:.3g} |")]
        assert row.endswith("| yes |" if r["track"] <= TRACKED else "| no |")
        assert r["cycles"] == r["optimal"] + r["limit"] + r["fallback"] == 3
    assert "camcoord experiment ..." in text
    figs = list((tmp_path / "figures" / "paper-reproduction").glob("highs_*.png"))
    assert len(figs) == 6
    assert "](figures/paper-reproduction/highs_fig6_max_lambda_max.png)" in text


def test_report_says_how_many_look_searches_each_cycle_ran():
    """The settings line names the look searches a cycle ran: the scenario's count, else the
    default that applied to its kind of cycle (a run's scenario.toml keeps 0 for "the default")."""
    from camcoord_rs.horizon import REALTIME_LOOK_SEARCHES
    from camcoord_rs.report import look_searches_text
    from camcoord_rs.starts import WORK_SEARCHES

    def sc(reach=True, realtime=True, **solver):
        return {"planner": {"realtime": realtime}, "solver": {"reach": reach, **solver}}

    assert look_searches_text(sc(look_searches=3)) == "3 look searches a cycle (`solver.look_searches`)"
    assert look_searches_text(sc(look_searches=0, work_limit=80)).startswith(f"{WORK_SEARCHES} look searches")
    assert look_searches_text(sc(look_searches=0, work_limit=0)).startswith(f"{REALTIME_LOOK_SEARCHES} look search ")
    assert "per core" in look_searches_text(sc(realtime=False, look_searches=0))
    assert look_searches_text(sc(reach=False, look_searches=2)) == "no look search"


def test_report_puts_every_cycle_in_exactly_one_bucket(run_dir, tmp_path):
    """A cycle stopped at its limit whose plan is a start (the solver did not beat it) counts as
    "limit", like one whose plan is the solver's incumbent; only the braking fallback is "no solution"."""
    import csv
    import shutil

    from camcoord_rs.report import summarize

    folder = tmp_path / "run"
    shutil.copytree(run_dir, folder)
    with open(folder / "cycles.csv") as f:
        cycles = list(csv.DictReader(f))
    outcomes = iter(
        [
            ("optimal", "warm_start:greedy"),
            ("time_limit", "warm_start:reach"),
            ("deadline", "fallback"),
            ("time_limit", "solver"),
            ("deadline", "warm_start:previous"),
            ("optimal", "fallback"),
        ]
    )
    for c in cycles:
        c["status"], c["source"] = next(outcomes)
    with open(folder / "cycles.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(cycles[0]))
        w.writeheader()
        w.writerows(cycles)
    _, rows = summarize(folder)
    by_count = {r["objects"]: (r["optimal"], r["limit"], r["fallback"]) for r in rows}
    assert by_count == {2: (1, 1, 1), 4: (1, 2, 0)}


def test_capacity_study_writes_figure_table_and_json(tmp_path, capsys):
    assert (
        main(
            [
                "capacity",
                "--objects",
                "2",
                "3",
                "--seeds",
                "0",
                "--steps",
                "32",
                "--first",
                "10",
                "--out",
                str(tmp_path),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads((tmp_path / "capacity.json").read_text())
    assert {(r["mode"], r["objects"]) for r in doc["rows"]} == {(m, n) for m in ("paper", "improved") for n in (2, 3)}
    for r in doc["rows"]:
        assert r["metric"] > 0 and r["cycles"] == {"paper": 3, "improved": 7}[r["mode"]]  # 32 steps, e = 15 / 5
        assert 0 <= r["tracked_steps"] <= 1
        # the share of steps agrees with the metric: a 95th percentile ≤ 10 means ≥ 95 % tracked
        assert (r["tracked_steps"] >= 0.95) == (r["metric"] <= 10) or abs(r["tracked_steps"] - 0.95) < 0.05
        # every object tracked at a step makes that step's share 1: the object share is never lower
        assert r["tracked_steps"] <= r["tracked_objects"] <= 1
        assert r["max_cycle_wall_time"] < 3 * 0.3  # the realtime budget, not the 10 s limit (noise allowed)
        # 32 steps, cycles of 15 from step 1: only steps 16-30 lie wholly in the window 10-32
        assert r["revisit_period"] == 67 and r["visits_needed_per_cycle"] == pytest.approx(15 * r["objects"] / 67)
        assert 0 <= r["visits_per_cycle"] <= r["objects"]
        assert 0 <= r["planned_hit_rate"] <= 1 and r["planned_looks"] > 0
    png = (tmp_path / "capacity.png").read_bytes()
    assert png[:4] == b"\x89PNG"
    # two panels (the metric, and the visits against those needed): twice as wide as the metric alone
    assert int.from_bytes(png[16:20], "big") == 14 * 120
    from camcoord_rs.capacity import capacity_figure

    old_rows = [
        {
            k: v
            for k, v in r.items()
            if k not in ("visits_per_cycle", "visits_needed_per_cycle", "revisit_period", "sighting_gap_p90")
        }
        for r in doc["rows"]
    ]
    width = int.from_bytes(capacity_figure(old_rows, tmp_path / "old.png").read_bytes()[16:20], "big")
    assert width == int(7.5 * 120)  # rows from before the visit statistics: the metric panel only
    text = (tmp_path / "capacity.md").read_text()
    # a study unlike the standard one says so, in the table, the JSON and under the figure's title
    assert doc["departures"] == ["run.steps=32", "metric from step 10"]
    assert text.startswith("Not the standard study: run.steps=32, metric from step 10.")
    assert "| 3 |" in text and "once every 67 steps" in text and "| 3 | 0.67 |" in text
    assert "planned looks that hit" in text and " %" in text.split("| 3 | 0.67 |")[1].splitlines()[0]


def test_capacity_study_names_what_it_changes_from_the_standard_study():
    from camcoord_rs.capacity import study_departures
    from camcoord_rs.scenario import paper_scenario_path

    assert study_departures(None, 1000, 200) == []
    assert study_departures(str(paper_scenario_path()), 1000, 200) == []  # the shipped file named is no departure
    assert study_departures("/x/my.toml", 1000, 200, ["solver.reach=false"]) == [
        "scenario my.toml",
        "solver.reach=false",
    ]


def test_capacity_study_runs_the_clairvoyant_bound(tmp_path):
    assert (
        main(
            [
                "capacity",
                "--objects",
                "2",
                "--seeds",
                "1",
                "--steps",
                "32",
                "--first",
                "10",
                "--modes",
                "improved",
                "clairvoyant",
                "--scheduler",
                "inline",
                "--out",
                str(tmp_path),
                "--quiet",
            ]
        )
        == 0
    )
    doc = json.loads((tmp_path / "capacity.json").read_text())
    assert [r["mode"] for r in doc["rows"]] == ["improved", "clairvoyant"]
    assert "clairvoyant" in (tmp_path / "capacity.md").read_text()
    with pytest.raises(ValueError, match="modes"):
        run_capacity(Scenario(run={"steps": 20}), [2], [0], modes=("oracle",), first=10)


def test_capacity_help_shows_real_defaults_only(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["capacity", "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: 1000)" in text and "(default: [0, 1, 2, 3])" in text
    # options without a value to show say what happens in their own words, once
    assert "(default: None)" not in text and "(default: False)" not in text
    assert text.count("(default: the shipped paper.toml)") == 1


def test_capacity_rows_plan_as_their_label_says(monkeypatch):
    # a scenario asking for the clairvoyant planner must not turn the paper/improved rows into it
    import types

    import camcoord_rs.experiment as experiment

    got = []

    def fake_simulate(scenario, n, seed):
        got.append((scenario.planner.mode, scenario.planner.clairvoyant, scenario.planner.realtime))
        cycle = types.SimpleNamespace(wall_time=0.1, source="greedy", status="time_limit")
        never = np.zeros((20, n), dtype=bool)
        return types.SimpleNamespace(
            series={"max_lambda_max": [1.0] * 20, "tracked_share": [1.0] * 20, "in_view": [0] * 20},
            cycles=[cycle],
            trajectory={
                "observed": never,
                "respawned": never,
                "planned": never,
                "lambda_max": np.ones((20, n)),
                "forecast_lambda": np.ones((20, n)),
                "planned_at_mean": never,
            },
            objects=n,
            seed=seed,
        )

    monkeypatch.setattr(experiment, "simulate", fake_simulate)
    rows = run_capacity(
        Scenario(run={"steps": 20}, planner={"clairvoyant": True}),
        [2],
        [0],
        modes=("paper", "improved", "clairvoyant"),
        first=10,
        scheduler="inline",
    )
    assert [r["mode"] for r in rows] == ["paper", "improved", "clairvoyant"]
    assert got == [("paper", False, True), ("improved", False, True), ("improved", True, True)]


def test_visit_statistics_count_distinct_objects_per_cycle_and_gaps_within_one_life():
    from camcoord_rs.sim.metrics import visit_statistics

    observed = np.zeros((12, 2), dtype=bool)
    respawned = np.zeros((12, 2), dtype=bool)
    observed[[1, 4, 8, 11], 0] = True  # steps 2, 5, 9, 12
    observed[[3, 5, 10], 1] = True  # steps 4, 6, 11 ...
    respawned[7, 1] = True  # ... and object 1 lands at step 8: the sighting at 11 is a new object's
    out = visit_statistics(observed, respawned, execute=3, first=4)
    # cycles 4-6, 7-9, 10-12 see 2, 1 and 2 distinct objects (step 2 lies before the window)
    assert out["visits_per_cycle"] == pytest.approx(5 / 3)
    # gaps 5->9, 9->12 and 4->6; not 6->11 across the respawn, not 2->5 from before the window
    assert out["sighting_gap_p90"] == pytest.approx(np.percentile([4, 3, 2], 90))
    # nothing seen twice, no whole cycle in the window: no statistic rather than a made-up one
    assert visit_statistics(observed[:5], respawned[:5], execute=3, first=4) == {
        "visits_per_cycle": None,
        "sighting_gap_p90": None,
    }
    with pytest.raises(ValueError, match="observed, respawned"):
        visit_statistics(observed, respawned[:, :1], execute=3)
    with pytest.raises(ValueError, match="execute, first"):
        visit_statistics(observed, respawned, execute=0)


def test_look_statistics_count_planned_looks_hits_and_bins():
    from camcoord_rs.sim.metrics import look_statistics

    planned = np.zeros((5, 3), dtype=bool)
    observed = np.zeros((5, 3), dtype=bool)
    lam = np.full((5, 3), 0.5)
    planned[0, 0] = observed[0, 0] = True  # before the window (first = 2): not counted
    planned[1, 0] = observed[1, 0] = True  # λ 0.5: a hit in the first bin
    planned[2, 1], lam[2, 1] = True, 10.0  # λ exactly 10 is tracked: second bin, a miss
    planned[3, 1] = observed[3, 1] = True
    lam[3, 1] = 3.0  # second bin, a hit
    planned[4, 2], lam[4, 2] = True, 5e3  # lost far beyond: last bin, a miss
    observed[4, 0] = True  # seen without a planned look
    out = look_statistics(planned, observed, lam, first=2)
    assert out["planned_looks"] == 4 and out["planned_hit_rate"] == pytest.approx(0.5)
    assert out["unplanned_sightings"] == 1
    assert out["hit_rate_by_uncertainty"] == [
        {"lambda_max": [0.0, 1.0], "planned_looks": 1, "hit_rate": 1.0},
        {"lambda_max": [1.0, 10.0], "planned_looks": 2, "hit_rate": 0.5},
        {"lambda_max": [10.0, 100.0], "planned_looks": 0, "hit_rate": None},
        {"lambda_max": [100.0, None], "planned_looks": 1, "hit_rate": 0.0},
    ]
    json.dumps(out)  # goes into metrics.json as it is
    nothing = look_statistics(planned[:, :0], observed[:, :0], lam[:, :0])
    assert nothing["planned_looks"] == 0 and nothing["planned_hit_rate"] is None
    with pytest.raises(ValueError, match="planned, observed, lam"):
        look_statistics(planned, observed, lam[:, :2])
    with pytest.raises(ValueError, match="first"):
        look_statistics(planned, observed, lam, first=6)
    lam[3, 1] = np.nan
    with pytest.raises(ValueError, match="lam: must be finite"):
        look_statistics(planned, observed, lam)


def test_planned_looks_are_the_looks_at_the_commanded_step():
    # planning on the true positions, with looks kept inside the view, every planned look finds its
    # object: a look recorded one step early or late, or for another object, would miss
    from camcoord_rs.experiment import run_visits, simulate
    from camcoord_rs.scenario import load_scenario, paper_scenario_path

    scenario = load_scenario(paper_scenario_path()).with_changes(
        {"planner": {"mode": "improved", "clairvoyant": True, "realtime": True}, "run": {"steps": 90}}
    )
    run = simulate(scenario, 5, 1)
    looks = run_visits(run, scenario)
    assert looks["planned_looks"] >= 10 and looks["planned_hit_rate"] >= 0.95


def test_improved_realtime_run_exports_the_model_it_solved(tmp_path):
    assert (
        main(
            [
                "experiment",
                "--mode",
                "improved",
                "--realtime",
                "--objects",
                "2",
                "--steps",
                "16",
                "--seed",
                "3",
                "--out",
                str(tmp_path),
                "--quiet",
                "--no-figures",
                "--export-mps",
                "0",
            ]
        )
        == 0
    )
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert len(doc["max_lambda_max"]) == 16 and doc["runs"][0]["seed"] == 3
    assert doc["visits"] == doc["runs"][0]["visits"] and doc["visits"]["revisit_period"] == 67
    # at cycle 0 both objects are swept (below): some planned looks are at sweep points, not means
    assert 0 < doc["visits"]["looks_at_mean"]["planned_looks"] < doc["visits"]["planned_looks"]
    s = load_scenario(tmp_path / "scenario.toml")
    assert s.planner.mode == "improved" and s.planner.realtime
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(tmp_path / "runs" / "n2_seed3_cycle0.mps"))
    # 6mp kinematic columns and (m + 1)p binaries per target; at cycle 0 both fresh objects (P0 = I,
    # spawned near the cameras' nadir) are swept: each is its mean plus 2 x 2 sweep points
    assert h.getLp().num_col_ == 6 * 2 * 30 + 3 * (2 * 5) * 30
