"""The paper's experiment (SPEC §8) run closed-loop: world ↔ receding-horizon controller."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Callable

import numpy as np

from .horizon import RecedingHorizon
from .sim.metrics import METRIC_NAMES, step_metrics
from .sim.world import PaperScenario, PaperWorld
from .tracking import KalmanBank

#: Per-step series written besides the metrics (49)–(52).
EXTRA_SERIES = ("solve_time", "gap", "status", "in_view")


def run_paper_experiment(scenario: PaperScenario, backend: str = "rust",
                         progress: Callable[[int, dict], None] | None = None) -> dict[str, list]:
    """Simulate ``scenario.steps`` steps and return the per-step series.

    Step t = 1..steps: the world moves, the filters predict (metrics over these a-priori
    estimates), the objects inside some camera's view are measured and their filters updated.
    ``progress(t, info)`` is called after every step.

    Returns
    -------
    dict of lists, each of length ``steps``
        ``step``, the metrics (49)–(52) of :data:`METRIC_NAMES`, and the latest cycle's
        ``solve_time`` (s), ``gap`` and ``status``, plus ``in_view`` (objects seen at that step).
    """
    s = scenario
    world = PaperWorld(s)
    bank = KalmanBank(world.states, np.tile(np.eye(9), (s.objects, 1, 1)), s.dt, s.accel_noise_var, s.meas_var,
                      backend=backend)
    ctrl = RecedingHorizon(world.rig, bank, s.dt, s.horizon, s.execute, time_limit=s.time_limit,
                           mip_rel_gap=s.mip_rel_gap, backend=backend)
    out: dict[str, list] = {"step": [], **{k: [] for k in METRIC_NAMES}, **{k: [] for k in EXTRA_SERIES}}
    for t in range(1, s.steps + 1):
        command = ctrl.next_command()
        respawned = world.step()
        ctrl.predict()
        if respawned.any():  # a new object is detected at its spawn: its filter restarts there
            idx = np.flatnonzero(respawned)
            bank.reset(idx, world.states[idx], np.tile(np.eye(9), (idx.size, 1, 1)))
        metrics = step_metrics(world.positions, bank.positions, bank.position_covs)
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
        cycle = ctrl.cycles[-1]
        out["step"].append(t)
        for k, v in metrics.items():
            out[k].append(v)
        out["solve_time"].append(cycle.solve_time)
        out["gap"].append(cycle.gap if math.isfinite(cycle.gap) else None)
        out["status"].append(cycle.status)
        out["in_view"].append(int(seen.sum()))
        if progress is not None:
            progress(t, {"solve_time": cycle.solve_time, "gap": cycle.gap, "status": cycle.status,
                         "in_view": int(seen.sum()), **metrics})
    return out


def run_sweep(object_counts, base: PaperScenario, out_dir, backend: str = "rust", show_progress: bool = True) -> dict:
    """One simulation per object count (same seed, hence same camera placement); writes
    ``metrics.json`` into ``out_dir`` and returns its content.

    ``metrics.json`` holds, for a single count, the per-step lists at top level
    (``metrics["max_lambda_max"]`` is a list); for several counts each series maps the count
    (as a string) to its list (``metrics["max_lambda_max"]["20"]``).
    """
    from tqdm import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = {}
    for n in object_counts:
        sc = replace(base, objects=int(n))
        bar = tqdm(total=sc.steps, desc=f"{n} objects", unit="step", disable=not show_progress, leave=True)

        def progress(t, info, bar=bar):
            bar.update(1)
            gap = info["gap"]
            bar.set_postfix(solve=f"{info['solve_time']:.2f}s", gap="-" if not math.isfinite(gap) else f"{gap:.1%}",
                            seen=info["in_view"], maxlam=f"{info['max_lambda_max']:.3g}", refresh=False)

        runs[str(n)] = run_paper_experiment(sc, backend=backend, progress=progress)
        bar.close()
    if len(runs) == 1:
        (only,) = runs.values()
        result = {"objects": int(object_counts[0]), **only}
    else:
        keys = runs[next(iter(runs))].keys()
        result = {"objects": [int(n) for n in object_counts], **{k: {n: r[k] for n, r in runs.items()} for k in keys}}
    result["scenario"] = {k: v for k, v in base.__dict__.items() if k != "objects"}
    (out_dir / "metrics.json").write_text(json.dumps(result, indent=1))
    return result
