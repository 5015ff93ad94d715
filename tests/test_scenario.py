"""Scenario files: the shipped paper scenario, validation errors that name the key, overrides."""

import math

import pytest

import camcoord_rs as cc
from camcoord_rs.cli import main
from camcoord_rs.scenario import Scenario, ScenarioError, apply_overrides, from_dict, load_scenario, paper_scenario_path


def test_shipped_paper_scenario_is_the_papers_experiment():
    s = load_scenario(paper_scenario_path())
    assert s == Scenario()
    run, cams = s.run, s.cameras
    assert run.objects == (5, 10, 15, 20) and run.steps == 500 and run.dt == 0.02
    assert (run.horizon, run.execute) == (30, 15)
    assert cams.fov == pytest.approx((math.pi / 12,) * 2)
    assert cams.angle_limit == pytest.approx(5 * math.pi) and cams.rate_limit == 10 and cams.accel_limit == 100
    assert cams.mount == pytest.approx((-math.pi / 2, 0.0))
    assert (s.solver.name, s.solver.time_limit) == ("highs", 10.0)


def test_resolved_scenario_round_trips(tmp_path):
    s = apply_overrides(
        Scenario(),
        [
            "solver.time_limit=2.5",
            "run.objects=[3, 4]",
            "solver.name=glpk",
            "improved.late_weight=0.5",
            "improved.max_searched=3",
            "cameras.positions=[[-12, 0.5], [12, 3]]",
        ],
    )
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    assert load_scenario(path) == s
    assert s.run.objects == (3, 4) and s.solver.name == "glpk" and s.solver.time_limit == 2.5
    assert (s.improved.late_weight, s.improved.max_searched) == (0.5, 3)
    assert s.cameras.positions == ((-12.0, 0.5), (12.0, 3.0))
    highs = apply_overrides(Scenario(), ["solver.highs.presolve=off", "solver.highs.mip_max_nodes=5"])
    assert highs.solver.highs == {"presolve": "off", "mip_max_nodes": 5}
    path.write_text(highs.to_toml())
    assert load_scenario(path) == highs


def test_the_shipped_file_lists_every_key():
    import tomllib

    data = tomllib.loads(paper_scenario_path().read_text())

    def keys(tables, prefix=""):
        return {
            k
            for name, v in tables.items()
            for k in (keys(v, f"{prefix}{name}.") if isinstance(v, dict) and v else {f"{prefix}{name}"})
        }

    assert keys(data) == keys(Scenario().to_dict())
    assert {f"improved.{name}" for name in cc.ImprovedPolicy.model_fields} <= keys(data)
    assert len(cc.ImprovedPolicy.model_fields) <= 12


def test_the_shipped_schema_is_the_scenarios_and_accepts_the_shipped_file():
    import json
    import tomllib

    from camcoord_rs.scenario import scenario_schema

    shipped = json.loads((paper_scenario_path().parent / "scenario.schema.json").read_text())
    assert shipped == json.loads(json.dumps(scenario_schema()))  # regenerate with: camcoord schema
    assert set(shipped["properties"]) == set(Scenario.model_fields)
    data = tomllib.loads(paper_scenario_path().read_text())
    improved = shipped["$defs"]["ImprovedPolicy"]["properties"]
    assert set(improved) == set(data["improved"])
    assert improved["late_weight"]["exclusiveMinimum"] == 0 and improved["late_weight"]["maximum"] == 1
    assert "description" in improved["late_weight"]


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[run]\nsteps = 10\nbogus = 1\n", "run.bogus: unknown key"),
        ("[camera]\ncount = 2\n", "camera: unknown key"),
        ("[cameras]\nrate_limit = -1.0\n", "cameras.rate_limit: must be > 0"),
        ("[cameras]\nfov = [0.2, 0.0]\n", "cameras.fov"),
        (
            "[cameras]\npositions = [[1.0, 2.0]]\n",
            r"cameras.positions: must give one \[x, z\] per camera \(cameras.count = 2\), got 1",
        ),
        (
            "[cameras]\npositions = [[1.0, 2.0, 3.0], [0, 0]]\n",
            r"cameras.positions.0: Tuple should have at most 2 items",
        ),
        ("[cameras]\npositions = [[1.0, nan], [0, 0]]\n", "cameras.positions: every value must be finite"),
        ("[cameras]\npositions = [1.0, 2.0]\n", "cameras.positions.0"),
        ('[cameras]\npositions = "origin"\n', "cameras.positions"),
        ("[run]\nsteps = 2.5\n", "run.steps: expected an integer, got 2.5"),
        ("[run]\nobjects = []\n", "run.objects"),
        ("[run]\nhorizon = 10\nexecute = 10\n", "run.execute: must be < run.horizon"),
        ('[solver]\nname = "cplex"\n', "solver.name"),
        ("[solver]\ntime_limit = 0\n", "solver.time_limit"),
        ("[objects]\nspawn_vy_min = 50.0\nspawn_vy_max = 40.0\n", "objects.spawn_vy_max"),
        ("run = 3\n", "run: expected a table"),
        ("[run\nsteps = 3\n", "not valid TOML"),
        ("[planner]\nlate_weight = 0.5\n", "planner.late_weight: unknown key \\(known: clairvoyant, mode, realtime\\)"),
        ("[improved]\nlate_weight = 1.5\n", "improved.late_weight: must be <= 1"),
        ("[improved]\nsweep_step = -1.0\n", "improved.sweep_step: must be >= 0"),
        ("[improved]\nmax_searched = 2.0\n", "improved.max_searched: expected an integer"),
        ("[improved]\nexecute = 0\n", "improved.execute: must be >= 1"),
        (
            '[run]\nhorizon = 10\nexecute = 5\n[planner]\nmode = "improved"\n[improved]\nexecute = 10\n',
            "improved.execute: must be < run.horizon",
        ),
        ('[solver]\nneighbourhood = "on"\nname = "glpk"\n', "solver.neighbourhood.*highs"),
        ("[solver]\ntighten = 1\n", "solver.tighten: expected true or false"),
        ('[planner]\nmode = "fast"\n', "planner.mode: must be one of"),
    ],
)
def test_malformed_scenarios_are_errors_naming_the_key(tmp_path, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=needle):
        load_scenario(path)


def test_missing_file_and_bad_override_are_errors(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="section.key=value"):
        apply_overrides(Scenario(), ["time_limit"])
    with pytest.raises(ScenarioError, match="cameras.accel_limit"):
        apply_overrides(Scenario(), ["cameras.accel_limit=-5"])
    with pytest.raises(ScenarioError, match="tracking.meas_var: expected a number"):
        from_dict({"tracking": {"meas_var": "small"}})
    with pytest.raises(ScenarioError, match="run.steps: must be > 0"):
        Scenario(run={"steps": 0})


def test_cli_reports_scenario_errors_with_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[cameras]\nangle_limit = -3.0\n")
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "--scenario", str(bad), "--out", str(tmp_path), "--quiet"])
    assert exc.value.code == 2
    assert "cameras.angle_limit" in capsys.readouterr().err


def test_fixed_camera_positions_place_the_cameras_and_keep_the_seeds_objects():
    import numpy as np

    from camcoord_rs.sim.world import PaperWorld

    drawn = PaperWorld(Scenario(), 6, seed=3)
    fixed = PaperWorld(apply_overrides(Scenario(), ["cameras.positions=[[-20, 1], [20, -1.5]]"]), 6, seed=3)
    np.testing.assert_array_equal(fixed.rig.positions, [[-20.0, 100.0, 1.0], [20.0, 100.0, -1.5]])
    assert not np.allclose(drawn.rig.positions, fixed.rig.positions)
    # the placement's draw still happens, so the objects and their random stream are the seed's
    np.testing.assert_array_equal(fixed.states, drawn.states)
    for _ in range(3):
        np.testing.assert_array_equal(fixed.step(), drawn.step())
    np.testing.assert_array_equal(fixed.states, drawn.states)
