"""Paired studies: several planner settings on the same seeds, each against the first
(``camcoord study NAME``).

A study file (TOML, shipped ones in ``camcoord_rs/studies/``) names the cells to run and the rows
to compare::

    description = "..."
    objects = [20]          # object counts
    seeds = 48              # seeds 0..47 (or a list)
    first = 200             # first step of the metric window
    [base]                  # scenario keys every row starts from (as --set takes them)
    "run.steps" = 1000
    "planner.mode" = "improved"
    [[rows]]
    name = "defaults"       # the first row is the reference
    [[rows]]
    name = "late_weight 0.4"
    set = { "improved.late_weight" = 0.4 }

Every (row, object count, seed) is one closed-loop run, a cell of a sweep
(:func:`~camcoord_rs.sweep.run_sweep`: a Dask cluster, every finished cell a row of
``results.parquet`` in the output folder, so an interrupted study rerun with the same folder
runs only the cells it lacks). A row is compared with the first on the same seeds: the mean
paired difference of the share of the window's steps with every object tracked, in points, and
its standard error (the standard deviation of the per-seed differences over √seeds).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .files import read_toml, write_text
from .scenario import ScenarioError, apply_overrides, load_scenario, paper_scenario_path
from .sweep import Cell, completed, row_kind

_STUDY_KEYS = {"description", "objects", "seeds", "first", "base", "rows"}


def study_dir() -> Path:
    """Folder of the shipped study files."""
    return Path(str(resources.files("camcoord_rs") / "studies"))


def shipped_studies() -> list[str]:
    """Names of the shipped studies."""
    return sorted(p.stem for p in study_dir().glob("*.toml"))


def _override(key: str, value: Any) -> str:
    """``key=value`` as ``--set`` takes it (the value written as TOML)."""
    import tomli_w

    return f"{key}={tomli_w.dumps({'v': value}).split('=', 1)[1].strip()}"


def load_study(name: str) -> dict:
    """A study by shipped name or path, checked: every row's settings must make a valid scenario."""
    path = Path(name)
    if not path.suffix:
        path = study_dir() / f"{name}.toml"
    if not path.exists():
        raise ValueError(f"study: no study {name!r} (shipped: {', '.join(shipped_studies())})")
    data = read_toml(path, "study")
    unknown = set(data) - _STUDY_KEYS
    if unknown:
        raise ValueError(f"study: unknown key(s) {sorted(unknown)} in {path} (known: {sorted(_STUDY_KEYS)})")
    rows = data.get("rows") or []
    if not rows or any("name" not in r for r in rows):
        raise ValueError(f"study: {path} needs [[rows]], each with a name")
    names = [r["name"] for r in rows]
    if len(set(names)) != len(names):
        raise ValueError(f"study: row names must be unique in {path}, got {names}")
    seeds = data.get("seeds", 4)
    seeds = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    base = [_override(k, v) for k, v in (data.get("base") or {}).items()]
    scenarios = {}
    for row in rows:
        extra = set(row) - {"name", "set"}
        if extra:
            raise ValueError(f"study: row {row['name']!r} has unknown key(s) {sorted(extra)} (known: name, set)")
        sets = base + [_override(k, v) for k, v in (row.get("set") or {}).items()]
        try:
            scenarios[row["name"]] = apply_overrides(load_scenario(paper_scenario_path()), sets)
        except ScenarioError as exc:
            raise ValueError(f"study: row {row['name']!r}: {exc}") from None
    steps = min(sc.run.steps for sc in scenarios.values())
    first = int(data.get("first", max(1, steps // 5)))
    if not 1 <= first <= steps:
        raise ValueError(f"study: first must lie in [1, {steps}], got {first}")
    keys = list((data.get("base") or {}) | {k: v for row in rows for k, v in (row.get("set") or {}).items()})
    return {
        "name": path.stem,
        "path": str(path),
        "description": data.get("description", ""),
        "objects": [int(n) for n in data.get("objects", [20])],
        "seeds": seeds,
        "first": first,
        "rows": names,
        "keys": keys,
        "scenarios": scenarios,
    }


def study_cells(study: dict) -> list[Cell]:
    """Every (row, object count, seed) of ``study`` as a sweep cell, named by its row; the keys
    the study sets are the table's columns."""
    out = []
    for row in study["rows"]:
        sc = study["scenarios"][row]
        for n in study["objects"]:
            for seed in study["seeds"]:
                scenario = sc.with_changes({"run": {"objects": [n], "seeds": [seed]}})
                out.append(Cell(row_kind(scenario), n, seed, tuple(study["keys"]), scenario, study["first"], row))
    return out


def run_study(study: dict, out_dir: Path, **sweep_options) -> list[dict]:
    """Every cell of ``study`` that ``out_dir/results.parquet`` lacks, as a sweep
    (:func:`~camcoord_rs.sweep.run_sweep`, which takes ``sweep_options``: ``scheduler``,
    ``workers``, ``show_progress``, ``on_cell``, ``describe``); returns every cell of the study,
    each its table row with its study ``row``, in the order rows, object counts, seeds."""
    cells, rows = completed(study_cells(study), out_dir, "study", **sweep_options)
    return [{"row": c.name, **rows[c.key]} for c in cells]


def paired(cells: list[dict], row: str, reference: str, n: int, key: str = "tracked_steps"):
    """Mean and standard error (points) of ``row`` minus ``reference`` in ``key`` over the seeds
    both have, at ``n`` objects; (nan, nan) with fewer than two seeds."""
    mine = {c["seed"]: c[key] for c in cells if c["row"] == row and c["objects"] == n}
    ref = {c["seed"]: c[key] for c in cells if c["row"] == reference and c["objects"] == n}
    d = np.array([mine[s] - ref[s] for s in sorted(set(mine) & set(ref))])
    if d.size < 2:
        return float("nan"), float("nan")
    return float(100 * d.mean()), float(100 * d.std(ddof=1) / np.sqrt(d.size))


def _signed(mean: float, se: float) -> str:
    """``+1.2 (0.3)`` / ``−1.2 (0.3)``, with a true minus sign."""
    return f"{mean:+.1f} ({se:.1f})".replace("-", "−")


def study_table(study: dict, cells: list[dict]) -> str:
    """Markdown table: per row and object count the means over seeds, and the paired difference
    against the first row."""
    reference = study["rows"][0]
    lines = [
        "| row | objects | seeds | object-steps tracked | steps with all tracked | vs first row (points, se) "
        "| median p95 of max λ_max, seeds tracked |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for row in study["rows"]:
        for n in study["objects"]:
            mine = [c for c in cells if c["row"] == row and c["objects"] == n]
            if not mine:
                continue
            diff = "–" if row == reference else _signed(*paired(cells, row, reference, n))
            lines.append(
                f"| {row} | {n} | {len(mine)} | {100 * np.mean([c['tracked_objects'] for c in mine]):.2f} % "
                f"| {100 * np.mean([c['tracked_steps'] for c in mine]):.1f} % | {diff} "
                f"| {np.median([c['metric'] for c in mine]):.3g}, {sum(c['tracked'] for c in mine)} of "
                f"{len(mine)} |"
            )
    return "\n".join(lines)


def write_study(study: dict, cells: list[dict], out_dir: Path) -> Path:
    """``study.md`` (the table, the study's description and the command) and ``study.json``."""
    md = out_dir / "study.md"
    write_text(
        md,
        f"# Study `{study['name']}`\n\n{study['description'].strip()}\n\n"
        f"Rerun: `camcoord study {study['name']} --out DIR` (seeds {study['seeds'][0]}–{study['seeds'][-1]}, "
        f"metric window from step {study['first']}).\n\n{study_table(study, cells)}\n",
    )
    write_text(
        out_dir / "study.json",
        json.dumps({"study": {k: v for k, v in study.items() if k != "scenarios"}, "cells": cells}, indent=1),
    )
    return md
