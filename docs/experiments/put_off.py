"""Session 20: were the objects that got lost looked at in the plans before? (docs/tracking-history.md,
"Looks put off, cycle after cycle")

    python put_off.py N SEEDS [--set section.key=value ...]

e.g. ``python put_off.py 20 0,1,2,3``. Runs ``paired.improved_scenario`` (improved mode,
real-time settings, 1000 steps, ``solver.work_limit`` 80 unless set) and records, for every plan, the first step at which it pays
a look at each object (at its mean or one of its search or sweep points). For every loss onset
after step 200 (λ_max passing 10) it looks at the plans of the 60 steps before: *put off* when
some plan had a look at the object but only after its executed steps, *executed* when one had a
look within them (which then missed, or was at a search or sweep point), *none* when no plan had
one. Prints the counts per seed (cumulative) and, over those plans, the share with no look at the
object, with one within the executed steps and with one after them.
"""

import sys

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs.experiment import simulate
from camcoord_rs.sim.metrics import TRACKED
from paired import improved_scenario

FIRST, BEFORE = 200, 60

args = sys.argv[1:]
n, seeds = int(args[0]), [int(x) for x in args[1].split(",")]
s = improved_scenario([a for a in args[2:] if a != "--set"])
e = s.cycle_execute
counts = dict(onsets=0, none=0, put_off=0, executed=0)
plans_before = []
_plain_replan = H.RecedingHorizon.replan
first_looks = []


def replan(self):
    out = _plain_replan(self)
    pays = out.looks.any(axis=0)  # (targets, p)
    first = np.full(self.bank.n, out.looks.shape[2])  # p: no look at the object
    for t in np.flatnonzero(pays.any(axis=1)):
        j = self.last_targets.objects[t]
        first[j] = min(first[j], int(np.argmax(pays[t])))
    first_looks.append(first)
    return out


H.RecedingHorizon.replan = replan
for seed in seeds:
    first_looks.clear()
    run = simulate(s, n, seed)
    first = np.array(first_looks)  # (cycles, n); cycle c starts at step c·e
    lam = np.asarray(run.trajectory["lambda_max"])
    for j in range(n):
        for a in np.flatnonzero((lam[1:, j] > TRACKED) & (lam[:-1, j] <= TRACKED)) + 1:
            if a < FIRST:
                continue
            k = first[max(a - BEFORE, 0) // e: a // e, j]
            counts["onsets"] += 1
            counts["none" if (k >= s.horizon).all() else "executed" if (k < e).any() else "put_off"] += 1
            plans_before.append(k)
    print(seed, counts, flush=True)
k = np.concatenate(plans_before)
print(f"plans in the {BEFORE} steps before an onset: no look at the object {np.mean(k >= s.horizon):.0%}, "
      f"one within the executed steps {np.mean(k < e):.0%}, only after them {np.mean((k >= e) & (k < s.horizon)):.0%}")
