"""Session 38: who is lost, by height against the cameras and horizontal distance from them
(docs/tracking-history.md,
"How many seeds a row needs; what caution costs the schedule; who is lost (session 38)").

    python height_losses.py SEEDS [--patch FILE] [section.key=value ...]     # e.g. 0-7

Simulates ``paired.py``'s loop (20 objects, work-bounded, improved mode; ``--patch`` and overrides
as there) on each seed and prints, over steps 200–1000, per band of the object's true height above
the cameras' mean height and of its true horizontal distance from the nearest camera: the share of
the object-steps, the loss onsets (λ_max crossing 10, from ≤ 10 at the step before) per 1000 of the
tracked object-steps and the share of all onsets; and, per height band, the median angular standard
deviation √λ_max / distance (rad) at the onsets against the half view.
"""

import sys

from paired import FIRST, apply_leading_patch, improved_scenario, row_of, seeds_of  # first: NumPy's BLAS kernels

import numpy as np  # noqa: E402

N = 20
HEIGHTS = [-np.inf, -60.0, -20.0, 20.0, np.inf]  # m, object height minus the cameras' mean height
NAMES = ["more than 60 m below", "20–60 m below", "within 20 m of their height", "more than 20 m above"]
RADII = [0.0, 10.0, 25.0, np.inf]  # m, horizontal distance from the nearest camera


def main(argv):
    seeds, rest = seeds_of(argv[0]), apply_leading_patch(argv[1:])
    from camcoord_rs.experiment import simulate
    from camcoord_rs.sim.metrics import TRACKED

    s = improved_scenario(rest)
    steps = np.zeros((len(HEIGHTS) - 1, len(RADII) - 1))
    tracked, onsets = steps.copy(), steps.copy()
    sigma_at_onset = [[] for _ in NAMES]
    half_view = None
    for seed in seeds:
        t = simulate(s, N, seed).trajectory
        print(f"seed {seed}:", {k: round(v, 4) for k, v in row_of(t).items()}, flush=True)
        lam, pos = np.asarray(t["lambda_max"]), np.asarray(t["true_pos"])  # (steps, n), (steps, n, 3)
        cams = np.asarray(t["camera_positions"])  # (m, 3)
        half_view = 0.5 * float(np.asarray(t["fov"]).min())
        d = pos[:, :, None, :] - cams[None, None]  # (steps, n, m, 3)
        radial = np.hypot(d[..., 0], d[..., 2]).min(axis=-1)
        dist = np.linalg.norm(d, axis=-1).min(axis=-1)
        height = pos[..., 1] - cams[:, 1].mean()
        h = np.digitize(height[FIRST:], HEIGHTS[1:-1])
        r = np.digitize(radial[FIRST:], RADII[1:-1])
        was = lam[FIRST - 1:-1] <= TRACKED
        onset = was & (lam[FIRST:] > TRACKED)
        np.add.at(steps, (h, r), 1)
        np.add.at(tracked, (h[was], r[was]), 1)
        np.add.at(onsets, (h[onset], r[onset]), 1)
        sig = np.sqrt(lam[FIRST:]) / np.maximum(dist[FIRST:], 1e-9)
        for b in range(len(NAMES)):
            sigma_at_onset[b].extend(sig[onset & (h == b)].tolist())
    print(f"\n20 objects, seeds {argv[0]}, {' '.join(rest) or 'defaults'}: {int(onsets.sum())} onsets; "
          f"cells: share of object-steps / onsets per 1000 tracked object-steps / share of the onsets")
    print("| height against the cameras | " + " | ".join(f"{RADII[k]:g}–{RADII[k + 1]:g} m" for k in range(len(RADII) - 1))
          + " | all | angular σ at onset (median, of the half view) |")
    print("|---|" + "---|" * (len(RADII) + 1))

    def cell(where):  # share of the object-steps / onsets per 1000 tracked object-steps / share of the onsets
        return (f"{steps[where].sum() / steps.sum():.0%} / {1000 * onsets[where].sum() / max(tracked[where].sum(), 1):.1f}"
                f" / {onsets[where].sum() / max(onsets.sum(), 1):.0%}")

    for b, name in enumerate(NAMES):
        cells = [cell((b, k)) for k in range(len(RADII) - 1)] + [cell(b)]
        sig = np.median(sigma_at_onset[b]) / half_view if sigma_at_onset[b] else float("nan")
        print(f"| {name} | " + " | ".join(cells) + f" | {sig:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
