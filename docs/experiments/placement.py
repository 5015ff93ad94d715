"""Session 31: how much of a run's result the cameras' placement decides (docs/tracking.md,
"Where the cameras stand").

    python placement.py ga3 clair pl5 pl15 pl30 pl60 --plot ../placement.png

For each stored ``paired.py`` run (``runs/TAG.json``; ``a+b`` pools runs on disjoint seeds):

- if SPEC §8 placed its cameras at random, the seeds' camera separation (horizontal distance
  between the two cameras) beside their share of steps with every object tracked and their
  metric: the correlation, the share of the steps' variance a line in the separation explains,
  and the seeds binned by separation (mean steps, median metric, seeds tracked). The placement is
  the world's first draw (``PaperWorld``), so it is the same for every object count and planner;
- if ``cameras.positions`` fixed them, the run's separation and the same summary over its seeds.

``--plot FILE`` draws the steps all tracked against the separation: a dot per seed of the random
placements, the mean and its standard error of every fixed placement.
"""

import json
import sys

from paired import OUT, _side_runs, improved_scenario  # first: it picks NumPy's BLAS kernels

import numpy as np  # noqa: E402

BINS = (0, 7, 11, 14, np.inf)  # metres of separation; about a third of the seeds in each of the first three


def drawn_separation(seed, scenario):
    from camcoord_rs.sim.world import PaperWorld

    xz = np.asarray(PaperWorld(scenario, 1, seed).rig.positions)[:, [0, 2]]
    return float(np.linalg.norm(xz[0] - xz[1]))


def fixed_separation(stored):
    """The separation a ``cameras.positions`` override sets (the same in every run pooled), or None."""
    from camcoord_rs.scenario import apply_overrides

    seps = set()
    for data in stored.values():
        fixed = [o for o in data["overrides"] if o.startswith("cameras.positions")]
        if fixed:
            xz = np.asarray(apply_overrides(improved_scenario([]), fixed).camera_positions)
            seps.add(round(float(np.linalg.norm(xz[0] - xz[1])), 9))
        else:
            seps.add(None)
    if len(seps) > 1:
        raise SystemExit(f"the runs pooled place their cameras differently: {sorted(map(str, seps))}")
    return seps.pop()


def summary(steps, metric):
    # the median as paired.py compare takes it (of the log10s: with an even count, the geometric mean of the middle two)
    return (f"steps all tracked {steps.mean():.1%}, median metric {10 ** np.median(np.log10(metric)):.3g}, "
            f"tracked {(metric <= 10).sum()} of {steps.size}")


def main(argv):
    plot = None
    if "--plot" in argv:
        at = argv.index("--plot")
        plot, argv = argv[at + 1], argv[:at] + argv[at + 2:]
    scenario = improved_scenario([])
    drawn, fixed = {}, {}
    for tag in argv:
        stored = {t: json.loads((OUT / f"{t}.json").read_text()) for t in tag.split("+")}
        (rows,) = _side_runs(tag, stored)
        seeds = sorted(rows, key=int)
        steps = np.array([rows[k]["steps"] for k in seeds])
        metric = np.array([rows[k]["metric"] for k in seeds])
        sep = fixed_separation(stored)
        if sep is not None:
            fixed[tag] = (sep, steps)
            print(f"{tag} ({len(seeds)} seeds, cameras {sep:g} m apart): {summary(steps, metric)}")
            continue
        sep = np.array([drawn_separation(int(k), scenario) for k in seeds])
        drawn[tag] = (sep, steps)
        r = np.corrcoef(sep, steps)[0, 1]
        print(f"{tag} ({len(seeds)} seeds, cameras placed by SPEC §8): separation against steps all tracked "
              f"r = {r:.2f} (R² {r * r:.2f}), against log10 metric r = {np.corrcoef(sep, np.log10(metric))[0, 1]:.2f}; "
              f"steps per metre {np.polyfit(sep, steps, 1)[0] * 100:+.2f} points")
        for lo, hi in zip(BINS[:-1], BINS[1:]):
            m = (sep >= lo) & (sep < hi)
            if m.any():
                print(f"   {lo:g}-{hi:g} m: {summary(steps[m], metric[m])}")
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.2))
        for tag, (sep, steps) in drawn.items():
            ax.scatter(sep, 100 * steps, s=14, alpha=0.6, label=f"{tag}: SPEC §8 placements, one dot per seed")
        if fixed:
            pts = sorted(fixed.values(), key=lambda v: v[0])
            x = [p[0] for p in pts]
            y = [100 * p[1].mean() for p in pts]
            e = [100 * p[1].std(ddof=1) / np.sqrt(p[1].size) for p in pts]
            ax.errorbar(x, y, yerr=e, fmt="o-", color="black", capsize=3,
                        label="cameras fixed at ±sep/2 about the spawn centre (mean ± se over seeds)")
        ax.set_xlabel("horizontal distance between the two cameras (m)")
        ax.set_ylabel("steps 200–1000 with every object tracked (%)")
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(plot, dpi=120)
        print(f"wrote {plot}")


if __name__ == "__main__":
    main(sys.argv[1:])
