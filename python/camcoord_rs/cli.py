"""The ``camcoord`` command: ``camcoord experiment`` runs a scenario (default: the paper's),
``camcoord plot DIR`` redraws an experiment folder's figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .capacity import CAPACITY_MODES, STUDY_FIRST, STUDY_STEPS
from .policy import MODES
from .scenario import ScenarioError, apply_overrides, load_scenario, paper_scenario_path
from .solvers import SOLVERS
from .starts import usable_cores
from .sweep import SWEEP_MODES, MissingExtra


class _DefaultsHelp(argparse.ArgumentDefaultsHelpFormatter):
    """Appends "(default: ...)" only where there is a default to show: not after options that
    default to None (their help says what happens then) or flags that default to off."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


#: Options that are shorthands for ``--set KEY=VALUE`` (those a command has).
_SHORTHANDS = (
    ("steps", "run.steps"),
    ("time_limit", "solver.time_limit"),
    ("mip_rel_gap", "solver.mip_rel_gap"),
    ("threads", "solver.threads"),
    ("work_limit", "solver.work_limit"),
)


def _shorthand_overrides(args) -> list[str]:
    """``KEY=VALUE`` for each shorthand option of :data:`_SHORTHANDS` given on the command line."""
    return [f"{key}={getattr(args, flag)}" for flag, key in _SHORTHANDS if getattr(args, flag, None) is not None]


def _scenario_from_args(args):
    scenario = load_scenario(args.scenario or paper_scenario_path())
    overrides = list(args.set or [])
    # the named options are shorthands for --set; they win over the file
    if args.objects:
        overrides.append(f"run.objects={list(args.objects)}")
    if args.seed is not None:
        overrides.append(f"run.seeds={list(args.seed)}")
    overrides += _shorthand_overrides(args)
    if args.solver:
        overrides.append(f'solver.name="{args.solver}"')
    if args.mode and args.modes:
        raise ValueError("--mode and --modes: give one of them (--mode X is --modes X)")
    if args.mode:
        overrides.append(f'planner.mode="{args.mode}"')
    if args.realtime:
        overrides.append("planner.realtime=true")
    return apply_overrides(scenario, overrides)


def _experiment(args) -> int:
    from .experiment import run_modes
    from .summary import verdict_lines, verdict_table

    scenario = _scenario_from_args(args)
    out = Path(args.out)
    modes = args.modes or [scenario.planner.mode]
    if not args.quiet:
        run, solver = scenario.run, scenario.solver
        budget = (
            f"work_limit={solver.work_limit} rounds"
            if solver.work_limit
            else "real time (e·Δt per cycle)"
            if scenario.planner.realtime
            else f"time_limit={solver.time_limit}s"
        )
        print(
            f"scenario: {args.scenario or paper_scenario_path()}  modes={modes} objects={list(run.objects)} "
            f"seeds={list(run.seeds)} steps={run.steps} solver={solver.name} {budget}  ->  {out}",
            file=sys.stderr,
        )
    rows = run_modes(
        scenario,
        modes,
        out,
        backend=args.backend,
        show_progress=not args.quiet,
        figures=not args.no_figures,
        snapshot_step=args.snapshot_step,
        animate=args.animate,
        export_mps=args.export_mps,
        setpoints=args.setpoints,
    )
    folders = [out / m for m in modes] if len(modes) > 1 else [out]
    print()
    print(verdict_table(rows))
    print()
    for line in verdict_lines(rows):
        print(line)
    print()
    print(
        f"wrote {out / 'summary.md'} and, per mode, metrics.json, metrics.csv, cycles.csv, scenario.toml"
        + ("" if args.no_figures else " and figures")
        + f" in {', '.join(map(str, folders))}"
    )
    if not args.no_figures:
        figures = ([out / "modes.png"] if len(modes) > 1 else []) + [f / "fig6_max_lambda_max.png" for f in folders]
        print("figures: " + ", ".join(map(str, figures)))
    return 0


def _plot(args) -> int:
    from .plots import write_figures

    for path in write_figures(
        args.folder, snapshot_step=args.snapshot_step, animate=args.animate, snapshot_run=args.run
    ):
        print(path)
    return 0


def _bench(args) -> int:
    from . import bench

    if args.from_json:
        medians = bench.from_pytest_benchmark(args.from_json)
        batch = bench.batch_table(bench.batch_from_pytest_benchmark(args.from_json))
        quality = bench.quality_table(bench.quality_from_pytest_benchmark(args.from_json))
        tables = [bench.table(medians) if medians else "", batch, quality]
        print("\n\n".join(t for t in tables if t))
        return 0
    else:
        sizes = [s for s in bench.SIZES if args.size is None or "x".join(map(str, s)) in args.size]
        medians = bench.run(
            sizes,
            with_filterpy=not args.no_filterpy,
            min_time=args.min_time,
            progress=None if args.quiet else (lambda line: print(line, file=sys.stderr)),
        )
    print(bench.table(medians))
    return 0


def _capacity(args) -> int:
    from .capacity import (
        capacity_table,
        format_optional,
        format_percent,
        run_capacity,
        study_departures,
        visits_table,
        write_capacity,
    )
    from .sweep import check_extra

    check_extra(args.scheduler)
    scenario = load_scenario(args.scenario or paper_scenario_path())
    scenario = apply_overrides(scenario, [f"run.steps={args.steps}", *(args.set or [])])

    def describe(row):
        return (
            f"metric {row['metric']:.4g}, all tracked at {100 * row['tracked_steps']:.0f} % of steps, "
            f"{100 * row['tracked_objects']:.0f} % of object-steps tracked, "
            f"{format_optional(row['visits_per_cycle'], '.1f')} objects seen per cycle "
            f"({format_optional(row['visits_needed_per_cycle'], '.1f')} needed), "
            f"{format_percent(row['planned_hit_rate'])} of planned looks hit "
            f"(median cycle {row['median_cycle_wall_time']:.3f} s)"
        )

    rows = run_capacity(
        scenario,
        args.objects,
        args.seeds,
        args.modes,
        first=args.first,
        out_dir=Path(args.out),
        scheduler=args.scheduler,
        workers=args.workers,
        show_progress=not args.quiet,
        describe=describe,
    )
    departures = study_departures(args.scenario, args.steps, args.first, args.set or [])
    write_capacity(rows, Path(args.out), departures)
    if departures:
        print(f"not the standard study: {', '.join(departures)}")
    print(capacity_table(rows))
    print()
    print(visits_table(rows))
    print(f"wrote {Path(args.out) / 'capacity.png'}, capacity.json, capacity.md, results.parquet and series/")
    return 0


def _report(args) -> int:
    from .report import write_report

    runs = {}
    for item in args.run:
        label, sep, folder = item.partition("=")
        if not sep:
            raise ValueError(f"--run {item!r}: expected LABEL=FOLDER")
        runs[label] = Path(folder)
    print(write_report(runs, Path(args.out), command=args.command_text or ""))
    return 0


def _study(args) -> int:
    from .study import load_study, run_study, shipped_studies, study_table, write_study

    if args.list or not args.name:
        for name in shipped_studies():
            print(f"{name}: {' '.join(load_study(name)['description'].split())}")
        return 0
    from .sweep import check_extra

    check_extra(args.scheduler)
    study = load_study(args.name)
    out = Path(args.out or f"study-{study['name']}")
    total = len(study["rows"]) * len(study["objects"]) * len(study["seeds"])
    if not args.quiet:
        print(
            f"study {study['name']}: {len(study['rows'])} rows x {len(study['objects'])} object counts x "
            f"{len(study['seeds'])} seeds = {total} runs  ->  {out}",
            file=sys.stderr,
        )

    def describe(cell):
        return (
            f"all tracked at {100 * cell['tracked_steps']:.1f} % of the steps, "
            f"{100 * cell['tracked_objects']:.2f} % of the object-steps"
        )

    cells = run_study(
        study, out, scheduler=args.scheduler, workers=args.workers, show_progress=not args.quiet, describe=describe
    )
    write_study(study, cells, out)
    print(study_table(study, cells))
    print(f"wrote {out / 'study.md'}, study.json, results.parquet and series/")
    return 0


def _sweep(args) -> int:
    from .sweep import build_grid, check_extra, run_sweep, sweep_figure, sweep_table

    check_extra(args.scheduler)
    sets = list(args.set or []) + _shorthand_overrides(args)
    if args.realtime:
        sets.append("planner.realtime=true")
    grid = build_grid(
        args.grid,
        scenario_file=args.scenario,
        objects=args.objects,
        seeds=args.seeds,
        modes=args.modes,
        sets=sets,
        first=args.first,
    )
    cells = grid.cells()
    out = Path(args.out)
    where = args.scheduler or f"a local cluster of {args.workers or usable_cores()} worker processes"
    if not args.quiet:
        axes = "".join(f" x {len(v)} {k}" for k, v in grid.axes.items() if len(v) > 1)
        print(
            f"sweep: {len(grid.modes)} modes x {len(grid.objects)} object counts x {len(grid.seeds)} seeds{axes} = "
            f"{len(cells)} cells on {where}  ->  {out / 'results.parquet'}",
            file=sys.stderr,
        )
    result = run_sweep(
        cells, out, scheduler=args.scheduler, workers=args.workers, csv=args.csv, show_progress=not args.quiet
    )
    varying = [k for k, v in grid.axes.items() if len(v) > 1]
    print(sweep_table(result.rows, varying))
    if result.rows and not args.no_figures:
        print(f"figure: {sweep_figure(result.rows, out / 'sweep.png', varying)}")
    print(
        f"{result.ran} cells run, {result.skipped} already in the table, {len(result.failures)} failed; "
        f"wrote {out / 'results.parquet'}" + (", results.csv" if args.csv else "") + f" and {out / 'series'}/"
    )
    if result.failures:
        print(f"failed cells (in {out / 'failures.json'}; a rerun tries them again):", file=sys.stderr)
        for label, error in result.failures:
            print(f"  {label}: {error}", file=sys.stderr)
        return 1
    return 0


def _schema(args) -> int:
    import json

    from .files import write_text
    from .scenario import scenario_schema

    text = json.dumps(scenario_schema(), indent=2) + "\n"
    if args.out:
        write_text(args.out, text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def _cluster_options(parser) -> None:
    """Where a sweep's runs go (camcoord sweep, capacity, study)."""
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="a running Dask scheduler to run on; inline: one run after another in this process "
        "(default: a local cluster)",
    )
    parser.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="camcoord", description="Coordinated pan/tilt camera planning.")
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser(
        "experiment",
        help="run a scenario (default: the paper's, docs/method.md §8) and write metrics, figures and a verdict",
        description="Run a scenario file (default: the shipped scenarios/paper.toml: the paper's experiment, HiGHS "
        "with 10 s per cycle) and print a verdict per object count and mode. Every key of the file can "
        "be overridden with --set section.key=value; the named options below are shorthands. "
        "The quick comparison: camcoord experiment --realtime --modes paper improved.",
    )
    ex.add_argument("--scenario", help="scenario TOML file (default: the shipped paper.toml)")
    ex.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=VALUE",
        help="override any scenario key, e.g. --set cameras.fov=[0.3,0.3] (repeatable)",
    )
    ex.add_argument("--objects", type=int, nargs="+", help="object counts, one simulation each (run.objects)")
    ex.add_argument("--seed", "--seeds", type=int, nargs="+", help="seeds, one simulation each (run.seeds)")
    ex.add_argument("--steps", type=int, help="simulated steps (run.steps)")
    ex.add_argument("--time-limit", type=float, help="solver time limit per cycle in s (solver.time_limit)")
    ex.add_argument("--mip-rel-gap", type=float, help="relative gap at which the solver stops (solver.mip_rel_gap)")
    ex.add_argument("--threads", type=int, help="solver threads, 0 = the solver's choice (solver.threads)")
    ex.add_argument(
        "--work-limit",
        type=int,
        metavar="ROUNDS",
        help="bound each cycle by work, not wall time: ROUNDS look-search rounds per search and no "
        "solver, reproducible under any load (solver.work_limit; 0 = by time)",
    )
    ex.add_argument("--solver", choices=SOLVERS, help="MILP solver (solver.name)")
    ex.add_argument("--mode", choices=MODES, help="observation policy (planner.mode)")
    ex.add_argument(
        "--modes",
        nargs="+",
        choices=MODES,
        metavar="MODE",
        help="run each of these modes (paper, improved), each into OUT/<mode>, and compare them",
    )
    ex.add_argument(
        "--realtime",
        action="store_true",
        help="bound each cycle by the wall time of its executed segment, e·Δt s (planner.realtime)",
    )
    ex.add_argument("--backend", choices=("rust", "numpy"), default="rust", help="preprocessing backend")
    ex.add_argument("--out", default=".", help="output folder (default: the working folder)")
    ex.add_argument("--snapshot-step", type=int, help="step shown in fig2_snapshot.png (default: the middle)")
    ex.add_argument("--animate", action="store_true", help="also write fig2_animation.gif")
    ex.add_argument(
        "--export-mps",
        type=int,
        nargs="+",
        metavar="CYCLE",
        help="write the MILP of these planning cycles (0-based) as runs/<run>_cycle<K>.mps",
    )
    ex.add_argument(
        "--setpoints",
        nargs="?",
        const="rad",
        choices=("rad", "deg"),
        help="also write the executed commands as time-stamped setpoints for real heads, "
        "setpoints/<run>.csv (offsets from the mount in rad, or deg)",
    )
    ex.add_argument("--no-figures", action="store_true", help="write the data files only")
    ex.add_argument("--quiet", action="store_true", help="no progress bars")
    ex.set_defaults(func=_experiment)

    be = sub.add_parser(
        "bench",
        help="time the Rust kernels against their NumPy twins and print medians and ratios",
        description="Times every kernel of benches/ side by side in one run (median wall time) and "
        "prints a markdown table; --from-json renders a pytest-benchmark JSON instead.",
    )
    be.add_argument("--size", nargs="+", metavar="MxNxP", help="only these sizes, e.g. 8x500x60")
    be.add_argument("--min-time", type=float, default=0.3, help="seconds of rounds per measurement")
    be.add_argument("--no-filterpy", action="store_true", help="skip the filterpy loops")
    be.add_argument("--from-json", help="table from `pytest benches/ --benchmark-json FILE` instead of timing")
    be.add_argument("--quiet", action="store_true", help="no per-measurement lines")
    be.set_defaults(func=_bench)

    ca = sub.add_parser(
        "capacity",
        help="tracking metric against the object count, paper vs improved mode, realtime",
        description="A sweep (camcoord sweep) of real-time runs over object counts, seeds and modes, then "
        "its figure and tables: OUT/capacity.png, capacity.md, capacity.json beside results.parquet. "
        "Rerunning with the same --out runs only the runs the table lacks.",
        formatter_class=_DefaultsHelp,
    )
    ca.add_argument("--objects", type=int, nargs="+", default=list(range(5, 65, 5)), help="object counts")
    ca.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3], help="seeds per count")
    ca.add_argument(
        "--modes",
        nargs="+",
        choices=CAPACITY_MODES,
        default=list(MODES),
        help="planner modes; clairvoyant: the improved mode planning on the true future positions (a diagnostic bound)",
    )
    ca.add_argument("--steps", type=int, default=STUDY_STEPS, help="simulated steps per run")
    ca.add_argument("--first", type=int, default=STUDY_FIRST, help="first step of the metric window")
    _cluster_options(ca)
    ca.add_argument("--scenario", help="scenario TOML file (default: the shipped paper.toml)")
    ca.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a scenario key (repeatable)")
    ca.add_argument("--out", default=".", help="output folder")
    ca.add_argument("--quiet", action="store_true", help="no per-run lines")
    ca.set_defaults(func=_capacity)

    rp = sub.add_parser("report", help="write the paper-reproduction report from experiment folders")
    rp.add_argument(
        "--run",
        action="append",
        required=True,
        metavar="LABEL=FOLDER",
        help="an experiment folder and its label, e.g. HiGHS=results/highs (repeatable)",
    )
    rp.add_argument("--out", default="docs/paper-reproduction.md", help="the markdown file to write")
    rp.add_argument("--command-text", help="the commands that made the folders, quoted in the report")
    rp.set_defaults(func=_report)

    st = sub.add_parser(
        "study",
        help="run a paired study (several settings on the same seeds) and print its table",
        description="Run a study file (shipped: capacity, levers, rigs; --list says what each is) "
        "and print, per row, the tracking shares and the paired difference against "
        "the first row. The runs are a sweep (camcoord sweep): every finished one is a row of "
        "OUT/results.parquet, and rerunning with the same --out runs only the rest.",
    )
    st.add_argument("name", nargs="?", help="a shipped study's name or a study TOML file")
    st.add_argument("--list", action="store_true", help="list the shipped studies")
    _cluster_options(st)
    st.add_argument("--out", help="output folder (default: study-NAME)")
    st.add_argument("--quiet", action="store_true", help="no per-run lines")
    st.set_defaults(func=_study)

    sw = sub.add_parser(
        "sweep",
        help="run a grid of closed-loop runs on a Dask cluster into one table (resumable)",
        description="Run every combination of modes, object counts, seeds and --set values as independent "
        "tasks on a Dask cluster (default: a local one, one worker process per core) and write each "
        "finished run as a row of OUT/results.parquet, its per-step series as OUT/series/HASH.parquet. "
        "Rerunning the same command runs only the cells the table lacks. docs/sweeps.md.",
    )
    sw.add_argument("--grid", help="grid TOML file (objects, seeds, modes, first, [set]); the options below win")
    sw.add_argument("--scenario", help="scenario TOML file (default: the grid's, else the shipped paper.toml)")
    sw.add_argument("--objects", type=int, nargs="+", help="object counts (default: the scenario's run.objects)")
    sw.add_argument("--seeds", type=int, nargs="+", help="seeds (default: the scenario's run.seeds)")
    sw.add_argument(
        "--modes",
        nargs="+",
        choices=SWEEP_MODES,
        metavar="MODE",
        help="row kinds: paper, improved, clairvoyant (the improved mode on the true future positions) "
        "(default: the scenario's planner.mode)",
    )
    sw.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=V1,V2,...",
        help="a scenario key and the values the sweep gives it, e.g. --set solver.work_limit=40,80 "
        "(one value: a fixed setting) (repeatable)",
    )
    sw.add_argument("--steps", type=int, help="simulated steps per run (run.steps)")
    sw.add_argument(
        "--work-limit",
        type=int,
        metavar="ROUNDS",
        help="bound each cycle by work, not wall time: reproducible on any worker (solver.work_limit)",
    )
    sw.add_argument("--time-limit", type=float, help="solver time limit per cycle in s (solver.time_limit)")
    sw.add_argument("--realtime", action="store_true", help="bound each cycle by e·Δt s (planner.realtime)")
    sw.add_argument("--first", type=int, help="first step of the metric window (default: the end of the first fifth)")
    _cluster_options(sw)
    sw.add_argument("--csv", action="store_true", help="also write OUT/results.csv")
    sw.add_argument("--no-figures", action="store_true", help="no OUT/sweep.png")
    sw.add_argument("--out", default="sweep", help="the sweep's folder (default: sweep)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar or per-cell lines")
    sw.set_defaults(func=_sweep)

    sc = sub.add_parser(
        "schema",
        help="print the JSON Schema of scenario files (for editors that check TOML)",
        description="The JSON Schema of scenario files: every table and key, its type, range and "
        "meaning. The shipped scenarios/paper.toml names it in its first line "
        "(#:schema), which editors with TOML support (Taplo, Even Better TOML) follow.",
    )
    sc.add_argument("--out", help="write it to this file instead of printing it")
    sc.set_defaults(func=_schema)

    pl = sub.add_parser("plot", help="redraw the figures of an experiment folder")
    pl.add_argument("folder", help="a folder written by camcoord experiment")
    pl.add_argument("--snapshot-step", type=int, help="step shown in fig2_snapshot.png (default: the middle)")
    pl.add_argument("--run", help="which run the snapshot shows, e.g. n20_seed0 (default: largest count)")
    pl.add_argument("--animate", action="store_true", help="also write fig2_animation.gif")
    pl.set_defaults(func=_plot)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ValueError, FileNotFoundError, MissingExtra) as exc:
        parser.exit(2, f"camcoord: error: {exc}\n")
    except KeyboardInterrupt as exc:
        # the running solve has been stopped (solvers._run_by); no traceback for a Ctrl-C
        parser.exit(130, f"camcoord: interrupted{'; ' + str(exc) if str(exc) else ''}\n")


if __name__ == "__main__":
    sys.exit(main())
