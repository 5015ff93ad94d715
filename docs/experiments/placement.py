"""Session 31: how much of a run's result the cameras' placement decides (docs/tracking-history.md,
"Where the cameras stand").

    python placement.py ga3 clair pl5 pl15 pl30 pl60 pl5at15 pl5at30 --geometry --plot ../figures/placement.png

For each stored ``paired.py`` run (``runs/TAG.json``; ``a+b`` pools runs on disjoint seeds):

- if SPEC §8 placed its cameras at random, the seeds' camera separation (horizontal distance
  between the two cameras) beside their share of steps with every object tracked and their
  metric: the correlation and the share of the steps' variance a line in the separation
  explains; the cameras' mean distance from the spawn centre (the origin, where the objects rise)
  beside it; and the seeds binned by each (mean steps, median metric, seeds tracked). The
  placement is the world's first draw (``PaperWorld``), so it is the same for every object count
  and planner;
- if ``cameras.positions`` fixed them, the run's separation, the cameras' mean distance from the
  spawn centre and their midpoint's, and the same summary over its seeds.

``--plot FILE`` draws the steps all tracked against the cameras' mean distance from the spawn
centre: a dot per seed of the random placements, the mean and its standard error of every fixed
placement (a line through those on either side of the centre, a red square for each other one).
``--geometry`` adds, for the random placements, two measures of what the cameras see from where
they stand (from the world alone, no planner: the true positions every 5th step of 200–1000) and
their correlation with the steps: the share of object-steps within 0.5 rad of *both* cameras'
verticals (where SPEC §4's azimuth box is narrowest), and the pairs of objects one view could
hold (less than a view apart in both local angles) per camera and for either camera.
"""

import json
import sys

from paired import OUT, _side_runs, improved_scenario  # first: it picks NumPy's BLAS kernels

import numpy as np  # noqa: E402

BINS = (0, 7, 11, 14, np.inf)  # metres of separation; about a third of the seeds in each of the first three
OFF_BINS = (0, 5, 7, 9, np.inf)  # metres of the cameras' mean distance from the spawn centre


def placement_of(xz):
    """(separation, the cameras' mean distance from the spawn centre, their midpoint's distance
    from it) of two cameras at horizontal positions ``xz`` (2, 2)."""
    xz = np.asarray(xz, dtype=np.float64)
    return (float(np.linalg.norm(xz[0] - xz[1])), float(np.linalg.norm(xz, axis=1).mean()),
            float(np.linalg.norm(xz.mean(axis=0))))


def drawn_placement(seed, scenario):
    """:func:`placement_of` the seed's drawn rig."""
    from camcoord_rs.sim.world import PaperWorld

    return placement_of(np.asarray(PaperWorld(scenario, 1, seed).rig.positions)[:, [0, 2]])


def seen_from(seed, scenario, n=20, first=200, steps=1000, every=5):
    """(share of object-steps near both cameras' verticals, pairs one view holds per camera, pairs
    one view of either camera holds), means over the steps sampled."""
    from camcoord_rs.geometry import local_angles
    from camcoord_rs.sim.world import PaperWorld

    world = PaperWorld(scenario, n, seed)
    rig = world.rig
    elevation_mount = np.asarray(rig.mount)[:, 0][:, None]
    upper = np.triu_indices(n, 1)
    both, per_camera, either, samples = 0.0, 0.0, 0.0, 0
    for t in range(1, steps + 1):
        world.step()
        if t < first or t % every:
            continue
        angles = local_angles(rig, world.positions[:, None, :])[:, :, 0]  # (m, n, 2): offsets from the mount
        # angle from the nearer vertical (nadir or zenith) = π/2 − |elevation|
        both += (np.pi / 2 - np.abs(angles[..., 0] + elevation_mount) < 0.5).all(axis=0).mean()
        d_el = np.abs(angles[:, :, None, 0] - angles[:, None, :, 0])
        d_az = np.abs((angles[:, :, None, 1] - angles[:, None, :, 1] + np.pi) % (2 * np.pi) - np.pi)
        fov = np.asarray(rig.fov)[:, None, None, :]
        pairs = ((d_el < fov[..., 0]) & (d_az < fov[..., 1]))[:, upper[0], upper[1]]  # (m, n(n-1)/2)
        per_camera += pairs.sum(axis=1).mean()
        either += pairs.any(axis=0).sum()
        samples += 1
    return both / samples, per_camera / samples, either / samples


def fixed_placement(stored):
    """:func:`placement_of` the cameras that a ``cameras.positions`` override places (the same in
    every run pooled), or None."""
    from camcoord_rs.scenario import apply_overrides

    placed = set()
    for data in stored.values():
        fixed = [o for o in data["overrides"] if o.startswith("cameras.positions")]
        if fixed:
            xz = apply_overrides(improved_scenario([]), fixed).camera_positions
            placed.add(tuple(round(x, 9) for x in placement_of(xz)))
        else:
            placed.add(None)
    if len(placed) > 1:
        raise SystemExit(f"the runs pooled place their cameras differently: {sorted(map(str, placed))}")
    return placed.pop()


def mean_se(steps):
    """Mean and standard error of per-seed shares, in percent."""
    return 100 * steps.mean(), 100 * steps.std(ddof=1) / np.sqrt(steps.size)


def summary(steps, metric):
    # the median as paired.py compare takes it (of the log10s: with an even count, the geometric mean of the middle two)
    return (f"steps all tracked {steps.mean():.1%}, median metric {10 ** np.median(np.log10(metric)):.3g}, "
            f"tracked {(metric <= 10).sum()} of {steps.size}")


def main(argv):
    plot, geometry = None, "--geometry" in argv
    argv = [a for a in argv if a != "--geometry"]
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
        placed = fixed_placement(stored)
        if placed is not None:
            fixed[tag] = (*placed, steps)
            print(f"{tag} ({len(seeds)} seeds, cameras {placed[0]:g} m apart, {placed[1]:g} m from the spawn centre "
                  f"on average, their midpoint {placed[2]:g} m): {summary(steps, metric)}")
            continue
        sep, off, _ = np.array([drawn_placement(int(k), scenario) for k in seeds]).T
        drawn[tag] = (off, steps)
        r = np.corrcoef(sep, steps)[0, 1]
        print(f"{tag} ({len(seeds)} seeds, cameras placed by SPEC §8): separation against steps all tracked "
              f"r = {r:.2f} (R² {r * r:.2f}), against log10 metric r = {np.corrcoef(sep, np.log10(metric))[0, 1]:.2f}; "
              f"steps per metre {np.polyfit(sep, steps, 1)[0] * 100:+.2f} points")
        both = np.column_stack([np.ones_like(sep), sep, off])
        fit = np.linalg.lstsq(both, steps, rcond=None)[0]
        r2 = 1 - ((steps - both @ fit) ** 2).sum() / ((steps - steps.mean()) ** 2).sum()
        print(f"   the cameras' mean distance from the spawn centre: r with steps {np.corrcoef(off, steps)[0, 1]:+.2f}; "
              f"with the separation, R² {r2:.2f} ({100 * fit[1]:+.2f} and {100 * fit[2]:+.2f} points a metre)")
        for name, x, bins in (("apart", sep, BINS), ("from the spawn centre", off, OFF_BINS)):
            for lo, hi in zip(bins[:-1], bins[1:]):
                m = (x >= lo) & (x < hi)
                if m.any():
                    print(f"   {lo:g}-{hi:g} m {name}: {summary(steps[m], metric[m])}")
        if geometry:
            seen = np.array([seen_from(int(k), scenario, stored[tag.split("+")[0]]["n"]) for k in seeds])
            for name, col in zip(("near both verticals", "pairs one view holds, per camera",
                                  "pairs one view of either camera holds"), seen.T):
                print(f"   {name}: mean {col.mean():.3g}, r with steps {np.corrcoef(col, steps)[0, 1]:+.2f}, "
                      f"with separation {np.corrcoef(col, sep)[0, 1]:+.2f}")
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.2))
        for tag, (off, steps) in drawn.items():
            ax.scatter(off, 100 * steps, s=14, alpha=0.6, label=f"{tag}: SPEC §8 placements, one dot per seed")
        centred = sorted((v for v in fixed.values() if v[2] < 1e-6), key=lambda v: v[1])
        if centred:
            y, e = zip(*(mean_se(v[3]) for v in centred))
            ax.errorbar([v[1] for v in centred], y, yerr=e, fmt="o-", color="black", capsize=3,
                        label="fixed, on either side of the spawn centre (mean ± se over seeds)")
        for tag, (sep, off, mid, steps) in fixed.items():
            if mid >= 1e-6:
                y, e = mean_se(steps)
                ax.errorbar([off], [y], yerr=[e], fmt="s", color="tab:red", capsize=3)
                ax.annotate(f"{tag}: both on one side, {sep:g} m apart", (off, y), textcoords="offset points",
                            xytext=(0, -22), ha="center", fontsize=8, color="tab:red")
        ax.set_xlabel("the cameras' mean horizontal distance from where the objects rise (m)")
        ax.set_ylabel("steps 200–1000 with every object tracked (%)")
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(plot, dpi=120)
        print(f"wrote {plot}")


if __name__ == "__main__":
    main(sys.argv[1:])
