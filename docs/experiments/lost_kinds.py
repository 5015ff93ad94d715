"""Session 29: which lost objects the plans search (docs/tracking-history.md, "Where the threshold lies",
"Which lost objects are searched").

    python lost_kinds.py N SEEDS [--patch FILE]

e.g. ``python lost_kinds.py 20 0,1,2,3``. Runs the work-bounded improved mode of ``paired.py`` (the
defaults, 1000 steps) per seed and splits its lost object-steps (λ_max above 10, steps 200–1000)
into those of objects the cycle in force searches (on their particle clusters) and those of objects
it plans on their predicted means (not searched: their angular uncertainty is below the search
threshold, or two others are searched), the latter by how many objects that cycle searches; and how
many of the latter are past λ_max 30. The rows match ``paired.py``'s (seed 0: 631 lost object-steps,
the 96.06 % of ``ga3``).
"""

import sys

import paired  # first: it loads the OpenBLAS kernels the stored rows were made with

import numpy as np  # noqa: E402

args = sys.argv[1:3] + paired.apply_leading_patch(sys.argv[3:])

import camcoord_rs.horizon as H  # noqa: E402
from camcoord_rs.experiment import simulate  # noqa: E402
from camcoord_rs.sim.metrics import TRACKED  # noqa: E402

records = []
_plain_replan = H.RecedingHorizon.replan


def replan(self):
    out = _plain_replan(self)
    records.append((self.steps_done, self.last_targets.searched.copy()))
    return out


H.RecedingHorizon.replan = replan
n, seeds = int(args[0]), paired.seeds_of(args[1])
total = np.zeros(6, dtype=int)
for seed in seeds:
    records.clear()
    lam = np.asarray(simulate(paired.improved_scenario([]), n, seed).trajectory["lambda_max"])  # (steps, n)
    steps = lam.shape[0]
    searched = np.zeros((steps, n), dtype=bool)
    count = np.zeros((steps, 1), dtype=int)
    # the cycle planned after step t0 commands steps t0 + 1 … t1, rows t0 … t1 − 1 of the trajectory
    for c, (t0, which) in enumerate(records):
        t1 = records[c + 1][0] if c + 1 < len(records) else steps
        searched[t0:t1, which] = True
        count[t0:t1] = which.size
    win = slice(paired.FIRST - 1, steps)
    lost, srch, cnt = lam[win] > TRACKED, searched[win], np.broadcast_to(count[win], lam[win].shape)
    plain = lost & ~srch
    row = np.array([lost.sum(), (lost & srch).sum(), (plain & (cnt == 0)).sum(), (plain & (cnt == 1)).sum(),
                    (plain & (cnt == 2)).sum(), (plain & (lam[win] > 30)).sum()])
    total += row
    print(f"seed {seed}: lost object-steps {row[0]}, searched {row[1]}, planned on the mean {row[2:5].sum()} "
          f"(cycles searching 0 / 1 / 2 others: {row[2]} / {row[3]} / {row[4]}; past λ_max 30: {row[5]})", flush=True)
print(f"all: lost {total[0]}, searched {total[1]} ({100 * total[1] / max(total[0], 1):.0f} %), on the mean "
      f"{total[2:5].sum()} ({100 * total[2:5].sum() / max(total[0], 1):.0f} %; 0 / 1 / 2 others searched: "
      f"{total[2]} / {total[3]} / {total[4]}; past λ_max 30: {total[5]})")
