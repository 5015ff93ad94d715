"""How many objects a rig keeps tracked: the paper scenario for many object counts, several
seeds, paper vs improved mode, each cycle bounded by its real-time budget (``camcoord capacity``).
Optionally also ``"clairvoyant"``: the improved mode planning on the true future positions
(``planner.clairvoyant``), what better estimates alone could give on the rig.

Tracking metric: the 95th percentile over steps ``first``..``steps`` of metric (52), max λ_max(P);
an object count is tracked for a seed when it is ≤ 10 (:data:`TRACKED`).

Beside it, why: how many distinct objects the cameras see per planning cycle, against the
number they must see to keep every object tracked (:func:`~camcoord_rs.tracking.revisit_period`:
each object at least once every G steps, so n objects need e·n/G per cycle of e steps; e is
``run.execute``, the paper's 15, in both modes, although the improved mode replans every
``planner.execute`` steps), and how
far apart the sightings of an object are (:func:`~camcoord_rs.sim.metrics.visit_statistics`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .files import write_text
from .scenario import Scenario, paper_scenario_path
from .sim.metrics import TRACKED
from .sweep import SWEEP_MODES

#: Rows of the study: the planner modes and the clairvoyant improved mode (a diagnostic), each
#: planning as its label says (:data:`~camcoord_rs.sweep.ROW_SETTINGS`).
CAPACITY_MODES = SWEEP_MODES

#: The standard study: 1000 steps, the metric over steps 200–1000 (``camcoord capacity``'s defaults).
STUDY_STEPS = 1000
STUDY_FIRST = 200


def study_departures(scenario_file: str | None, steps: int, first: int, overrides=()) -> list[str]:
    """What a study's settings change from the standard study (the shipped paper scenario, 1000
    steps, the metric from step 200, no overrides), one short phrase each; empty for that study.
    Shown on the figure and in the table so that a figure made otherwise is not read as it."""
    if scenario_file is None or Path(scenario_file).resolve() == paper_scenario_path().resolve():
        out = []
    else:
        out = [f"scenario {Path(scenario_file).name}"]
    if steps != STUDY_STEPS:
        out.append(f"run.steps={steps}")
    if first != STUDY_FIRST:
        out.append(f"metric from step {first}")
    return out + list(overrides)


def run_capacity(
    scenario: Scenario,
    counts,
    seeds,
    modes=("paper", "improved"),
    first: int = STUDY_FIRST,
    out_dir=None,
    **sweep_options,
) -> list[dict]:
    """One real-time closed-loop simulation per (mode, count, seed), run as a sweep
    (:func:`~camcoord_rs.sweep.run_sweep`, which takes ``sweep_options``: ``scheduler``,
    ``workers``, ``show_progress``, ``on_cell``, ``describe``) into ``out_dir/results.parquet``,
    resumable (``out_dir`` None: a temporary folder); returns a row for each, in the order modes,
    counts, seeds."""
    import tempfile

    from .sweep import Grid, completed

    grid = Grid(
        scenario.with_changes({"planner": {"realtime": True}}),
        [int(n) for n in counts],
        [int(s) for s in seeds],
        list(modes),
        first=first,
    )
    cells = grid.cells()  # the grid's errors before a scratch folder or a cluster starts
    with tempfile.TemporaryDirectory() as scratch:
        cells, rows = completed(cells, scratch if out_dir is None else out_dir, "capacity", **sweep_options)
    return [rows[c.key] for c in cells]


def _median(values) -> float | None:
    """Median of the values that are not None (None if there are none)."""
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def summary(rows: list[dict]) -> dict:
    """mode -> count -> {median, min, max, tracked (seeds), seeds, tracked_steps (median share of
    the window's steps at which every object is tracked), tracked_objects (median share of the
    window's object-steps that are tracked), visits_per_cycle, visits_needed_per_cycle,
    sighting_gap_p90, planned_hit_rate and hit_rate_at_mean (the hit rate of the looks at
    objects' predicted means only) (medians over seeds; see
    :func:`~camcoord_rs.experiment.run_visits`)}."""
    out: dict = {}
    for r in rows:
        out.setdefault(r["mode"], {}).setdefault(r["objects"], []).append(r)
    summ: dict = {}
    for mode, by_n in out.items():
        summ[mode] = {}
        for n, rs in sorted(by_n.items()):
            v = [r["metric"] for r in rs]
            summ[mode][n] = {
                "median": float(np.median(v)),
                "min": float(min(v)),
                "max": float(max(v)),
                "tracked": int(sum(x <= TRACKED for x in v)),
                "seeds": len(v),
                "tracked_steps": float(np.median([r.get("tracked_steps", np.nan) for r in rs])),
                "tracked_objects": float(np.median([r.get("tracked_objects", np.nan) for r in rs])),
                **{
                    k: _median(r.get(k) for r in rs)
                    for k in ("visits_per_cycle", "visits_needed_per_cycle", "sighting_gap_p90", "planned_hit_rate")
                },
                "hit_rate_at_mean": _median(r.get("hit_rate_at_mean") for r in rs),
            }
    return summ


#: One colour per row kind, the same in every figure.
_MODE_COLORS = {"paper": "tab:red", "improved": "tab:blue", "clairvoyant": "tab:green"}


def _revisit_periods(rows: list[dict]) -> list[int]:
    """The revisit periods the rows were measured against (one, unless they mix scenarios)."""
    return sorted({r["revisit_period"] for r in rows if r.get("revisit_period") is not None})


def _visits_panel(ax, rows: list[dict], summ: dict) -> None:
    """Distinct objects seen per cycle against the number needed, per mode (rows that have them);
    ``summ`` is :func:`summary` of ``rows``."""
    for mode, color in ((m, _MODE_COLORS[m]) for m in summ):
        ns = [n for n in sorted(summ[mode]) if summ[mode][n]["visits_per_cycle"] is not None]
        if not ns:
            continue
        per_seed = {
            n: [
                r["visits_per_cycle"]
                for r in rows
                if r["mode"] == mode and r["objects"] == n and r.get("visits_per_cycle") is not None
            ]
            for n in ns
        }
        ax.fill_between(ns, [min(per_seed[n]) for n in ns], [max(per_seed[n]) for n in ns], color=color, alpha=0.15)
        label = "clairvoyant improved mode" if mode == "clairvoyant" else f"{mode} mode"
        ax.plot(ns, [summ[mode][n]["visits_per_cycle"] for n in ns], "o-", color=color, label=label)
    needed = {r["objects"]: r["visits_needed_per_cycle"] for r in rows if r.get("visits_needed_per_cycle") is not None}
    periods = _revisit_periods(rows)
    if needed:
        ns = sorted(needed)
        ax.plot(
            ns,
            [needed[n] for n in ns],
            "k--",
            lw=1,
            label=f"needed: every object once per {', '.join(map(str, periods))} steps",
        )
    ax.set_xlabel("objects")
    ax.set_ylabel("distinct objects seen per planning cycle")
    ax.set_title("Visits: what the cameras make vs what tracking needs")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def capacity_figure(rows: list[dict], path: Path, departures=()) -> Path:
    """The tracking metric against the object count per mode; beside it, when the rows have them,
    the distinct objects seen per cycle against the number needed (:func:`~camcoord_rs.experiment.run_visits`).
    ``departures`` (:func:`study_departures`), when any, are named under the title."""
    from .plots import _pyplot, finish

    plt = _pyplot()
    summ = summary(rows)
    if any(r.get("visits_per_cycle") is not None for r in rows):
        fig, (ax, side) = plt.subplots(1, 2, figsize=(14, 4.8), dpi=120)
        _visits_panel(side, rows, summ)
    else:  # rows from before the visit statistics existed
        fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    for mode, color in ((m, _MODE_COLORS[m]) for m in summ):
        ns = sorted(summ[mode])
        med = [summ[mode][n]["median"] for n in ns]
        lo = [summ[mode][n]["min"] for n in ns]
        hi = [summ[mode][n]["max"] for n in ns]
        ax.fill_between(ns, lo, hi, color=color, alpha=0.15)
        label = "clairvoyant improved mode" if mode == "clairvoyant" else f"{mode} mode"
        ax.plot(ns, med, "o-", color=color, label=f"{label} (median, band = min–max over seeds)")
        xs = [r["objects"] for r in rows if r["mode"] == mode]
        ys = [r["metric"] for r in rows if r["mode"] == mode]
        ax.plot(xs, ys, ".", color=color, alpha=0.5, ms=4)
    ax.axhline(TRACKED, color="grey", ls="--", lw=1, label=f"tracked: ≤ {TRACKED:g}")
    ax.set_yscale("log")
    ax.set_xlabel("objects")
    ax.set_ylabel("95th percentile of max λ_max(P)")
    title = "Tracking capacity of two cameras, real-time planning (each cycle within e·Δt)"
    if departures:
        title += "\nnot the standard study: " + ", ".join(departures)
    ax.set_title(title, fontsize=10 if departures else None)
    return finish(fig, ax, path)


def capacity_table(rows: list[dict]) -> str:
    summ = summary(rows)
    modes = list(summ)
    counts = sorted({n for m in modes for n in summ[m]})
    head = (
        "| objects | "
        + " | ".join(f"{m}: median (min–max), tracked seeds, steps all tracked, object-steps tracked" for m in modes)
        + " |"
    )
    lines = [head, "|---:|" + "---|" * len(modes)]
    for n in counts:
        cells = []
        for m in modes:
            c = summ[m].get(n)
            cells.append(
                "–"
                if c is None
                else f"{c['median']:.3g} ({c['min']:.3g}–{c['max']:.3g}), {c['tracked']}/{c['seeds']}, "
                f"{100 * c['tracked_steps']:.0f} %, {100 * c['tracked_objects']:.0f} %"
            )
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_optional(value, spec: str) -> str:
    """``value`` formatted by ``spec``, or a dash for None (a statistic a run did not have)."""
    return "–" if value is None else format(value, spec)


def format_percent(share) -> str:
    """A share as a whole percentage, or a dash for None."""
    return "–" if share is None else f"{100 * share:.0f} %"


def visits_table(rows: list[dict]) -> str:
    """Distinct objects seen per cycle against those needed, the 90th-percentile gap between
    sightings and the share of planned looks that found their object, per mode and object count
    (medians over seeds)."""
    summ = summary(rows)
    modes = list(summ)
    counts = sorted({n for m in modes for n in summ[m]})
    periods = _revisit_periods(rows)
    lines = [
        f"Each object must be seen at least once every {', '.join(map(str, periods)) or '?'} steps to stay "
        "tracked (`revisit_period`).",
        "",
        "| objects | needed per cycle | "
        + " | ".join(f"{m}: seen per cycle, gap p90 (steps), planned looks that hit (at the mean)" for m in modes)
        + " |",
        "|---:|---:|" + "---|" * len(modes),
    ]
    for n in counts:
        needed = _median(summ[m][n]["visits_needed_per_cycle"] for m in modes if n in summ[m])
        cells = [
            "–"
            if n not in summ[m]
            else f"{format_optional(summ[m][n]['visits_per_cycle'], '.2f')}, "
            f"{format_optional(summ[m][n]['sighting_gap_p90'], '.0f')}, "
            f"{format_percent(summ[m][n]['planned_hit_rate'])} "
            f"({format_percent(summ[m][n]['hit_rate_at_mean'])})"
            for m in modes
        ]
        lines.append(f"| {n} | {format_optional(needed, '.2f')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_capacity(rows: list[dict], out_dir: Path, departures=()) -> dict:
    """``capacity.json`` (the rows, their summary and ``departures``), ``capacity.png`` and
    ``capacity.md`` in ``out_dir``; ``departures`` (:func:`study_departures`) head the table and the
    figure when any."""
    out_dir.mkdir(parents=True, exist_ok=True)
    departures = list(departures)
    doc = {
        "rows": rows,
        "summary": {m: {str(n): v for n, v in s.items()} for m, s in summary(rows).items()},
        "tracked_threshold": TRACKED,
        "departures": departures,
    }
    write_text(out_dir / "capacity.json", json.dumps(doc, indent=1))
    capacity_figure(rows, out_dir / "capacity.png", departures)
    head = f"Not the standard study: {', '.join(departures)}.\n\n" if departures else ""
    write_text(out_dir / "capacity.md", head + capacity_table(rows) + "\n\n" + visits_table(rows) + "\n")
    return doc
