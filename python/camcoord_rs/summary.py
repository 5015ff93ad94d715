"""What a closed-loop run achieved, in a few numbers, and the verdict table of an experiment.

An object is *tracked* while λ_max of its position covariance is at most
:data:`~camcoord_rs.sim.metrics.TRACKED` (10 length²); a run keeps its object count tracked when
the 95th percentile of max λ_max (metric (52)) over the metric window is at most that. The window
leaves out the first fifth of the run, where every filter still starts from its spawn.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .files import write_text
from .sim.metrics import TRACKED


def window_start(steps: int) -> int:
    """First step (1-based) of the metric window of a run of ``steps`` steps: the end of its first
    fifth (step 200 of 1000, as ``camcoord capacity`` takes it)."""
    return max(1, steps // 5)


def cycle_budget(scenario) -> float | None:
    """Seconds each planning cycle of ``scenario`` may take: e·Δt in real time, else the solver's
    time limit; None for cycles bounded by work (no clock)."""
    if scenario.solver.work_limit:
        return None
    if scenario.planner.realtime:
        return scenario.cycle_execute * scenario.run.dt
    return scenario.solver.time_limit


def run_summary(run, scenario, first: int | None = None) -> dict:
    """The summary of one run (a :class:`~camcoord_rs.experiment.RunResult` of ``scenario``).

    Returns
    -------
    dict
        ``objects``, ``seed``; ``metric``: the 95th percentile of max λ_max over steps
        ``first``..end (default :func:`window_start`); ``tracked``: metric ≤ TRACKED;
        ``tracked_steps``: share of those steps with every object tracked; ``tracked_objects``:
        share of the object-steps tracked; ``cycles``; ``budget`` (s, None when bounded by
        work); ``cycles_within_budget``; ``median_cycle_wall_time``, ``max_cycle_wall_time`` (s);
        ``fallback_cycles`` (plans that were the braking fallback); ``failed_cycles`` (cycles that
        braked because of an error, status ``"fallback:error: ..."``: the planning raised, see
        :meth:`~camcoord_rs.RecedingHorizon.replan`, or the solver failed with no start to fall
        back on); ``sightings`` (object-steps measured over the
        whole run).
    """
    steps = len(run.series["max_lambda_max"])
    first = window_start(steps) if first is None else first
    lam = np.asarray(run.series["max_lambda_max"][first - 1 :])
    metric = float(np.percentile(lam, 95))
    walls = [c.wall_time for c in run.cycles]
    budget = cycle_budget(scenario)
    return {
        "objects": run.objects,
        "seed": run.seed,
        "metric": metric,
        "tracked": bool(metric <= TRACKED),
        # steadier than the 95th percentile, which one lost object decides
        "tracked_steps": float(np.mean(lam <= TRACKED)),
        "tracked_objects": float(np.mean(run.series["tracked_share"][first - 1 :])),
        "cycles": len(run.cycles),
        "budget": budget,
        "cycles_within_budget": None if budget is None else int(sum(w <= budget for w in walls)),
        "median_cycle_wall_time": float(np.median(walls)),
        "max_cycle_wall_time": float(np.max(walls)),
        "fallback_cycles": int(sum(c.source == "fallback" for c in run.cycles)),
        "failed_cycles": int(sum(c.status.startswith("fallback:error") and c.source == "fallback" for c in run.cycles)),
        "sightings": int(np.sum(run.series["in_view"])),
    }


def verdict_table(rows: list[dict]) -> str:
    """Markdown table, one row per (object count, mode) of ``rows`` (each a :func:`run_summary`
    with a ``mode``; several seeds of one cell are pooled: medians, seeds tracked)."""
    cells: dict[tuple[int, str], list[dict]] = {}
    for r in rows:
        cells.setdefault((r["objects"], r["mode"]), []).append(r)
    lines = [
        "| objects | mode | object-steps tracked | p95 of max λ_max | tracked | cycles within budget |",
        "|---:|---|---:|---:|---|---:|",
    ]
    order = {mode: k for k, mode in enumerate(dict.fromkeys(r["mode"] for r in rows))}
    for (n, mode), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], order[kv[0][1]])):
        share = float(np.median([r["tracked_objects"] for r in rs]))
        metric = float(np.median([r["metric"] for r in rs]))
        tracked = sum(r["tracked"] for r in rs)
        verdict = ("yes" if tracked else "no") if len(rs) == 1 else f"{tracked} of {len(rs)} seeds"
        within = [r["cycles_within_budget"] for r in rs]
        budget = (
            "n/a (work limit)" if any(w is None for w in within) else f"{sum(within)} / {sum(r['cycles'] for r in rs)}"
        )
        lines.append(f"| {n} | {mode} | {100 * share:.1f} % | {metric:.3g} | {verdict} | {budget} |")
    return "\n".join(lines)


def verdict_lines(rows: list[dict]) -> list[str]:
    """One sentence per mode: the object counts it keeps tracked."""
    out = []
    for mode in dict.fromkeys(r["mode"] for r in rows):
        mine = [r for r in rows if r["mode"] == mode]
        counts = sorted({r["objects"] for r in mine})
        kept = [n for n in counts if all(r["tracked"] for r in mine if r["objects"] == n)]
        if kept == counts:
            what = f"keeps every object count tracked ({', '.join(map(str, counts))})"
        elif kept:
            lost = ", ".join(str(n) for n in counts if n not in kept)
            what = f"keeps {', '.join(map(str, kept))} objects tracked, not {lost}"
        else:
            what = f"keeps none of {', '.join(map(str, counts))} objects tracked"
        out.append(f"{mode} mode {what} (tracked: 95th percentile of max λ_max ≤ {TRACKED:g}).")
        failed = sum(r.get("failed_cycles", 0) for r in mine)
        if failed:
            out.append(
                f"{mode} mode: {failed} planning cycles failed and braked instead "
                "(their causes are the status column of cycles.csv)."
            )
    return out


def write_summary(rows: list[dict], out_dir: Path) -> tuple[Path, Path]:
    """``summary.md`` (the verdict table and sentences) and ``summary.json`` (the rows)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md = out_dir / "summary.md"
    write_text(md, verdict_table(rows) + "\n\n" + "\n".join(verdict_lines(rows)) + "\n")
    js = out_dir / "summary.json"
    write_text(
        js,
        json.dumps(
            {"tracked_threshold": TRACKED, "rows": rows},
            indent=1,
            default=lambda v: None if isinstance(v, float) and math.isnan(v) else v,
        ),
    )
    return md, js
