"""Scenario files: the shipped paper scenario, validation errors that name the key, overrides."""

import math

import pytest

from camcoord_rs.cli import main
from camcoord_rs.scenario import (Scenario, ScenarioError, apply_overrides, from_dict, load_scenario,
                                  paper_scenario_path)


def test_shipped_paper_scenario_is_spec_8():
    s = load_scenario(paper_scenario_path())
    assert s == Scenario()
    assert s.objects == (5, 10, 15, 20) and s.steps == 500 and s.dt == 0.02
    assert (s.horizon, s.execute) == (30, 15)
    assert s.fov == pytest.approx((math.pi / 12,) * 2)
    assert s.angle_limit == pytest.approx(5 * math.pi) and s.rate_limit == 10 and s.accel_limit == 100
    assert s.mount == pytest.approx((-math.pi / 2, 0.0))
    assert (s.solver, s.time_limit) == ("highs", 10.0)


def test_resolved_scenario_round_trips(tmp_path):
    s = apply_overrides(Scenario(), ["solver.time_limit=2.5", "run.objects=[3, 4]", "solver.name=glpk",
                                     "planner.hit_power=0.5", "planner.max_looks=2",
                                     "cameras.positions=[[-12, 0.5], [12, 3]]"])
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    assert load_scenario(path) == s
    assert s.objects == (3, 4) and s.solver == "glpk" and s.time_limit == 2.5
    assert (s.policy.hit_power, s.policy.max_looks) == (0.5, 2)
    assert s.camera_positions == ((-12.0, 0.5), (12.0, 3.0))


def test_the_shipped_file_lists_every_key_the_improved_mode_has():
    import tomllib
    from dataclasses import fields

    from camcoord_rs.policy import ImprovedPolicy

    data = tomllib.loads(paper_scenario_path().read_text())
    listed = {f"{section}.{key}" for section, table in data.items() for key in table}
    assert listed == {f"{section}.{key}" for section, table in Scenario().to_dict().items() for key in table}
    assert {f"planner.{f.name}" for f in fields(ImprovedPolicy)} <= listed


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[run]\nsteps = 10\nbogus = 1\n", "run.bogus: unknown key"),
        ("[camera]\ncount = 2\n", "camera.count: unknown key"),
        ("[cameras]\nrate_limit = -1.0\n", "cameras.rate_limit: must be > 0"),
        ("[cameras]\nfov = [0.2, 0.0]\n", "cameras.fov"),
        ("[cameras]\npositions = [[1.0, 2.0]]\n", r"cameras.positions: must give one \[x, z\] per camera \(cameras.count = 2\), got 1"),
        ("[cameras]\npositions = [[1.0, 2.0, 3.0], [0, 0]]\n", r"cameras.positions: every entry must be \[x, z\].*\[1.0, 2.0, 3.0\]"),
        ("[cameras]\npositions = [[1.0, nan], [0, 0]]\n", "cameras.positions: every entry must be"),
        ("[cameras]\npositions = [1.0, 2.0]\n", "cameras.positions: every entry must be"),
        ("[cameras]\npositions = \"origin\"\n", "cameras.positions: expected list"),
        ("[run]\nsteps = 2.5\n", "run.steps: expected int"),
        ("[run]\nobjects = []\n", "run.objects"),
        ("[run]\nhorizon = 10\nexecute = 10\n", "run.execute: must be < run.horizon"),
        ("[solver]\nname = \"cplex\"\n", "solver.name"),
        ("[solver]\ntime_limit = 0\n", "solver.time_limit"),
        ("[objects]\nspawn_vy_min = 50.0\nspawn_vy_max = 40.0\n", "objects.spawn_vy_max"),
        ("run = 3\n", "run: expected a table"),
        ("[run\nsteps = 3\n", "not valid TOML"),
        ("[planner]\npair_gap = -2\n", "planner.pair_gap"),
        ("[planner]\nlook_decay = 1.5\n", "planner.look_decay"),
        ("[planner]\nhit_power = -1.0\n", "planner.hit_power: must be finite and >= 0"),
        ("[planner]\nmax_looks = 2.0\n", "planner.max_looks: expected int"),
        ("[planner]\nexecute = 0\n", "planner.execute: must be >= 1"),
        ("[run]\nhorizon = 10\nexecute = 5\n[planner]\nmode = \"improved\"\nexecute = 10\n",
         "planner.execute: must be < run.horizon"),
        ("[planner]\nneighbourhood = \"on\"\n[solver]\nname = \"glpk\"\n", "planner.neighbourhood.*highs"),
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
    with pytest.raises(ScenarioError, match="tracking.meas_var"):
        from_dict({"tracking": {"meas_var": "small"}})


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
