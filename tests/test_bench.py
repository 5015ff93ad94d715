"""The benchmark cases run and their table renders (nothing here is timed against a target)."""

import json

import numpy as np

from camcoord_rs import bench
from camcoord_rs.cli import main


def test_every_case_runs_at_the_small_size():
    groups = bench.cases(2, 20, 30)
    assert set(groups) == {
        "local_angles",
        "milp_assembly",
        "kalman_forecast",
        "kalman_step",
        "cycle_preprocessing",
        "reach_search",
        "tour",
    }
    assert "reach_search" not in bench.cases(1, bench.REACH_MAX_OBJECTS + 1, 2, with_filterpy=False)
    assert "tour" not in bench.cases(1, bench.TOUR_MAX_OBJECTS + 1, 2, with_filterpy=False)
    for impls in groups.values():
        for fn in impls.values():
            fn()
    # same inputs for both implementations: their outputs agree
    r, q = groups["local_angles"]["rust"](), groups["local_angles"]["numpy"]()
    np.testing.assert_allclose(r, q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        groups["kalman_forecast"]["rust"]()[0], groups["kalman_forecast"]["filterpy"](), rtol=1e-12
    )
    # a fixed amount of search, not a deadline: the same plan from both
    np.testing.assert_array_equal(groups["reach_search"]["rust"](), groups["reach_search"]["numpy"]())
    tour = groups["tour"]["rust"]()
    np.testing.assert_array_equal(tour, groups["tour"]["numpy"]())
    assert (tour >= 0).sum() >= 10  # the tour visits most objects, not none


def test_table_gives_the_ratios_and_the_cycle_share(tmp_path, capsys):
    fake = {"benchmarks": []}
    for group, impls in {
        "local_angles": {"rust": 1.0, "numpy": 4.0},
        "milp_assembly": {"rust": 1.0, "numpy": 5.0, "copy": 0.5},
        "cycle_preprocessing": {"rust": 0.02, "numpy": 0.3},
    }.items():
        for impl, t in impls.items():
            fake["benchmarks"].append(
                {"params": {"size": [8, 500, 60]}, "extra_info": {"group": group, "impl": impl}, "stats": {"median": t}}
            )
    path = tmp_path / "b.json"
    path.write_text(json.dumps(fake))
    assert main(["bench", "--from-json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "| local_angles | 1e+03 | 4e+03 |  | numpy/rust 4.0× |" in out
    assert "numpy/rust 5.0×; rust/copy 2.00" in out
    assert "numpy/rust 15.0×; 6.7% of a 0.3 s cycle" in out


def test_the_batch_table_compares_each_row_with_its_case_base(tmp_path, capsys):
    rows = [
        ("budget", 8, "loop", 2.4, 700.0),
        ("budget", 8, "batch, 2 workers", 1.2, 710.0),
        ("work", 64, "batch, 1 worker", 6.0, 690.0),
        ("work", 64, "batch, 2 workers", 3.0, 690.0),
    ]
    fake = {
        "benchmarks": [
            {
                "params": {"size": size},
                "extra_info": dict(group="plan_batch", case=case, problems=size, impl=impl, median_objective=obj),
                "stats": {"median": wall},
            }
            for case, size, impl, wall, obj in rows
        ]
    }
    path = tmp_path / "b.json"
    path.write_text(json.dumps(fake))
    assert main(["bench", "--from-json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "| 8, 0.3 s per problem | batch, 2 workers | 1.2 | 0.50 | 2.00 | 710.0 |" in out
    assert "| 64, work limit 80 rounds | batch, 2 workers | 3 | 0.50 | 2.00 | 690.0 |" in out
    assert out.index("| loop |") < out.index("| batch, 2 workers | 1.2")


def test_bench_command_times_a_size(capsys):
    assert main(["bench", "--size", "2x20x30", "--min-time", "0", "--no-filterpy", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| (2, 20, 30) | milp_assembly |" in out
