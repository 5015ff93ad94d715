"""Session 24: where the sightings go (docs/tracking.md, "A tour across cycles").

    python sightings.py SEED [--patch FILE] [section.key=value ...]

Simulates one seed of ``paired.py``'s loop (20 objects, work-bounded, improved mode) and prints the
row ``paired.py`` would store, how often each camera sees some object and how many, the visits
(runs of consecutive steps an object is seen) and the λ_max at which those after step 200 start,
and the share of the look-steps the plans place at predicted means that find their object, by the
λ_max the plan's forecast gave it. ``--patch`` executes a patch first (its settings from the
environment, as in ``paired.py``).
"""

import sys

import numpy as np

from paired import FIRST, improved_scenario

N = 20


def main(argv):
    seed, rest = int(argv[0]), argv[1:]
    if rest[:1] == ["--patch"]:
        exec(compile(open(rest[1]).read(), rest[1], "exec"), {"__name__": "patch"})
        rest = rest[2:]
    from camcoord_rs.experiment import simulate
    from camcoord_rs.geometry import in_view
    from camcoord_rs.sim.metrics import TRACKED
    from camcoord_rs.sim.world import PaperWorld

    s = improved_scenario(rest)
    t = simulate(s, N, seed).trajectory
    lam, seen = np.asarray(t["lambda_max"]), np.asarray(t["observed"])
    worst = lam[FIRST - 1:].max(axis=1)
    print(f"seed {seed}: metric {np.percentile(worst, 95):.6g}, steps {(worst <= TRACKED).mean():.4f}, "
          f"object-steps {(lam[FIRST - 1:] <= TRACKED).mean():.4f}, visits {int(seen[FIRST - 1:].sum())}")
    rig = PaperWorld(s, N, seed).rig
    views = in_view(rig, np.asarray(t["camera_angles"]).transpose(1, 0, 2), np.asarray(t["true_pos"]).transpose(1, 0, 2))
    for i, v in enumerate(views):  # (n, steps) per camera
        busy = v.any(axis=0)
        print(f"camera {i}: sees some object at {busy.mean():.1%} of the steps, {v.sum(axis=0)[busy].mean():.2f} when it does")
    edges = np.diff(np.vstack([np.zeros((1, N), bool), seen, np.zeros((1, N), bool)]).astype(int), axis=0)
    starts, ends = np.nonzero(edges.T == 1), np.nonzero(edges.T == -1)  # (object, step) pairs, in the same order
    length = ends[1] - starts[1]
    late = starts[1] >= FIRST - 1
    at = lam[starts[1][late], starts[0][late]]
    periods = (lam.shape[0] - FIRST + 1) / 67
    print(f"visits: {length.size}, {length.mean():.2f} steps on average; after step {FIRST}: {late.sum()} "
          f"({late.sum() / N / periods:.2f} per object per 67 steps), starting at λ_max "
          + ", ".join(f"< {q:g}: {(at < q).mean():.0%}" for q in (0.3, 1, 3, 10)))
    planned, forecast = np.asarray(t["planned_at_mean"])[FIRST - 1:], np.asarray(t["forecast_lambda"])[FIRST - 1:]
    hit = seen[FIRST - 1:]
    out = [f"look-steps at means: {planned.sum()}, {hit[planned].mean():.1%} hit"]
    for lo, hi in ((0, 1), (1, 3), (3, 10), (10, np.inf)):
        m = planned & (forecast > lo) & (forecast <= hi)
        out.append(f"λ_max in ({lo}, {hi:g}]: {m.sum()} ({m.sum() / planned.sum():.0%}), "
                   f"{hit[m].mean() if m.any() else float('nan'):.0%} hit")
    print("; ".join(out))


if __name__ == "__main__":
    main(sys.argv[1:])
