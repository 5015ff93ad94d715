"""Single planning cycles of docs/tracking-history.md's session-10 section: the twelve instances
``bench.make_inputs(2, 20, 30, seed)``, seeds 0-11, against the best plans known
(``benches/data/best_plans_2x20x30.npz``, re-valued here).

    python plan_quality.py plan [T]                  # plan(time_limit=T, default 0.3) vs the previous planner
    python plan_quality.py search SECS THREADS RESTART [SEEDS]   # the look search alone

Research script, not part of the package (private functions; may break when they change).
"""

import sys
import time
from pathlib import Path

import numpy as np

import camcoord_rs as cc
from camcoord_rs import bench, solve
from camcoord_rs.milp import DEFAULT_FOV_MARGIN

STORED = np.load(Path(__file__).resolve().parents[2] / "benches" / "data" / "best_plans_2x20x30.npz")
INPUTS = {s: bench.make_inputs(2, 20, 30, seed=s) for s in range(12)}


def model_and_value(i):
    model = cc.build_milp(i.rig, i.state, i.positions, i.weights, bench.DT)
    return model, solve._plan_valuer(i.weights, model)


def best_known(s):
    i = INPUTS[s]
    model, value = model_and_value(i)
    return solve._candidate(i.rig, i.state, STORED[f"seed{s}"], bench.DT, model, value, "stored").value


def compare_plans(budget):
    """plan() as shipped vs the previous planner (greedy with 25 % of the budget, no look search)."""
    ratios = {"previous": [], "shipped": []}
    for s, i in INPUTS.items():
        best = best_known(s)
        for name, kw in (("previous", {"reach": False}), ("shipped", {})):
            t0 = time.perf_counter()
            out = cc.plan(i.rig, i.state, i.positions, i.weights, bench.DT, time_limit=budget, **kw)
            ratios[name].append(out.objective / best)
            print(s, name, f"{out.objective:.1f} {out.objective / best:.3f} {time.perf_counter() - t0:.3f} s", flush=True)
    for name, r in ratios.items():
        print(name, "median ratio to the best known", f"{np.median(r):.3f}")


def search_alone(secs, threads, restart, seeds):
    """The look search alone: median over instances of the ratio to the best known, per search seed."""
    rows = []
    for s, i in INPUTS.items():
        model, value = model_and_value(i)
        best = best_known(s)
        row = []
        for rs in seeds:
            acc = solve.reach_accels(model, i.rig, i.state, i.weights, bench.DT, DEFAULT_FOV_MARGIN, seed=rs,
                                     max_seconds=secs, max_stale=10**9, restart_after=restart, threads=threads)
            row.append(solve._candidate(i.rig, i.state, acc, bench.DT, model, value, "reach").value / best)
        rows.append(row)
        print(s, " ".join(f"{x:.3f}" for x in row), flush=True)
    med = np.median(np.array(rows), axis=0)
    print("median per search seed", " ".join(f"{x:.3f}" for x in med), "mean", f"{med.mean():.3f}")


if __name__ == "__main__":
    if sys.argv[1] == "plan":
        compare_plans(float(sys.argv[2]) if len(sys.argv) > 2 else 0.3)
    else:
        seeds = [int(x) for x in sys.argv[5].split(",")] if len(sys.argv) > 5 else [0]
        search_alone(float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), seeds)
