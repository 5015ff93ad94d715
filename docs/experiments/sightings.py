"""Session 24: where the sightings go (docs/tracking-history.md, "A tour across cycles").

    python sightings.py SEED [--patch FILE] [section.key=value ...]

Simulates one seed of ``paired.py``'s loop (20 objects, work-bounded, improved mode) and prints the
row ``paired.py`` would store, how often each camera sees some object and how many, the visits
(runs of consecutive steps an object is seen) and the λ_max at which those after step 200 start,
and the share of the look-steps the plans place at predicted means that find their object, by the
λ_max the plan's forecast gave it. ``--patch`` executes a patch first (its settings from the
environment, as in ``paired.py``).
"""

import sys

from paired import FIRST, apply_leading_patch, improved_scenario, row_of  # first: it picks NumPy's BLAS kernels

import numpy as np  # noqa: E402

N = 20


def main(argv):
    seed, rest = int(argv[0]), argv[1:]
    rest = apply_leading_patch(rest)
    from camcoord_rs.experiment import simulate
    from camcoord_rs.geometry import in_view
    from camcoord_rs.sim.world import PaperWorld
    from camcoord_rs.tracking import revisit_period

    s = improved_scenario(rest)
    t = simulate(s, N, seed).trajectory
    lam, seen = np.asarray(t["lambda_max"]), np.asarray(t["observed"])
    print(f"seed {seed}:", {k: round(v, 4) for k, v in row_of(t).items()})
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
    period = revisit_period(s.dt, s.accel_noise_var, s.meas_var)  # 67 steps here
    periods = (lam.shape[0] - FIRST + 1) / period
    print(f"visits: {length.size}, {length.mean():.2f} steps on average; after step {FIRST}: {late.sum()} "
          f"({late.sum() / N / periods:.2f} per object per {period} steps), starting at λ_max "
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
