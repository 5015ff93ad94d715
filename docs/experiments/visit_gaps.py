"""Session 17: how the real planner's schedule differs from the clairvoyant one's (docs/tracking-history.md,
"Where the truth stands").

    python visit_gaps.py N SEEDS [--budget X] [--set planner.KEY=VALUE ...]

e.g. ``python visit_gaps.py 20 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15`` and the same with
``--set planner.clairvoyant=true``. Runs `camcoord_rs.experiment.simulate` (improved mode, real
time, 1000 steps) per seed and prints, over steps 200–1000: the capacity rows (median metric,
seeds tracked, steps with every object tracked, object-steps tracked); the visits (runs of
consecutive steps with the object in some camera's view): how many a run, their length, the
gaps between them; the loss onsets (λ_max passing 10): how many a run, steps since the last
visit ended, the share of objects never seen since they spawned; onsets per 100 steps by how many
objects are lost already (does one loss bring more?); the loss episodes: median and 90th
percentile length, the share of lost object-steps in episodes of 50 steps or more, and how those
long episodes end (found, the object lands and respawns, or the run ends). ``--budget X`` gives
every cycle X times its real-time budget (session 15's diagnostic).
"""

import sys
from dataclasses import replace

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs.experiment import simulate
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED

FIRST, LONG, MAX_LOST = 200, 50, 4


def from_argv(argv):
    """(N, seeds, scenario) from the command line above (``--budget`` patches the loop)."""
    args = list(argv)
    n, seeds = int(args[0]), [int(x) for x in args[1].split(",")]
    args = args[2:]
    if "--budget" in args:
        at = args.index("--budget")
        budget = float(args[at + 1])
        del args[at:at + 2]
        plain_init = H.RecedingHorizon.__init__

        def more_time(self, *a, **k):
            plain_init(self, *a, **k)
            self.plan_options["time_limit"] *= budget

        H.RecedingHorizon.__init__ = more_time
    overrides = [a for a in args if a != "--set"]
    s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
                steps=1000)
    return n, seeds, s


def runs_of(flags):
    """(starts, ends) of the runs of True in a 1-d bool array (ends exclusive)."""
    edges = np.diff(np.r_[0, flags.astype(int), 0])
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def pct(values, q):
    """The q-th percentile of ``values``, nan for none (no onsets at 5 objects)."""
    return float(np.percentile(values, q)) if len(values) else np.nan


def report(trajectories, n, seeds):
    """Print the rows above for ``trajectories`` (simulate's, one per seed)."""
    rows, dwell, gaps, since, never, lengths = [], [], [], [], [], []
    by_lost, long_ends = np.zeros((2, MAX_LOST + 1)), {"found": 0, "landed": 0, "run end": 0}
    for T in trajectories:
        lam, seen, spawned = (np.asarray(T[k]) for k in ("lambda_max", "observed", "respawned"))
        steps = lam.shape[0]
        lost = lam > TRACKED
        window = lam[FIRST:].max(axis=1)
        rows.append((np.percentile(window, 95), (window <= TRACKED).mean(), (~lost[FIRST:]).mean()))
        onsets = lost[1:] & ~lost[:-1]  # (steps - 1, n): object j passes 10 at step t + 1
        already = np.minimum(lost[:-1].sum(axis=1), MAX_LOST)
        for t in range(FIRST, steps - 1):
            by_lost[:, already[t]] += (1, onsets[t].sum())
        for j in range(n):
            st, en = runs_of(seen[:, j])
            dwell += list((en - st)[st >= FIRST])
            gaps += list((st[1:] - en[:-1])[st[1:] >= FIRST])
            births = np.flatnonzero(spawned[:, j])
            for t in np.flatnonzero(onsets[:, j]) + 1:
                if t < FIRST:
                    continue
                ended = en[en <= t]
                if len(ended):
                    since.append(t - ended[-1])
                born = births[births <= t]
                never.append(not seen[born[-1] if len(born) else 0:t, j].any())
            ls, le = runs_of(lost[:, j])
            lengths += list((le - ls)[ls >= FIRST])
            for a, b in zip(ls, le):
                if a >= FIRST and b - a >= LONG:
                    how = "run end" if b >= steps else ("landed" if spawned[b - 1:b + 1, j].any() else "found")
                    long_ends[how] += 1
    metric, all_steps, objsteps = np.array(rows).T
    runs = len(rows)
    dwell, gaps, lengths = np.array(dwell), np.array(gaps), np.array(lengths)
    print(f"{n} objects, seeds {seeds}: median metric {np.median(metric):.3g}, tracked {int((metric <= TRACKED).sum())}/{runs}, "
          f"steps all tracked {100 * all_steps.mean():.1f} %, object-steps {100 * objsteps.mean():.2f} %")
    print(f"visits {len(dwell) / runs:.0f} a run, {dwell.mean():.2f} steps long ({100 * (dwell == 1).mean():.0f} % one step); "
          f"gaps median {pct(gaps, 50):.0f}, 90th percentile {pct(gaps, 90):.0f} steps")
    print(f"onsets {len(never) / runs:.1f} a run, a median {pct(since, 50):.0f} steps after the last visit ended "
          f"(quartiles {pct(since, 25):.0f}-{pct(since, 75):.0f}); "
          f"{100 * np.mean(never) if never else np.nan:.0f} % of objects never seen since they spawned")
    print("onsets per 100 steps with k objects lost already: " + ", ".join(
        f"k={k}{'+' if k == MAX_LOST else ''} {100 * by_lost[1, k] / by_lost[0, k]:.2f} "
        f"({100 * by_lost[0, k] / by_lost[0].sum():.1f} % of steps)" for k in range(MAX_LOST + 1) if by_lost[0, k]))
    print(f"episodes median {pct(lengths, 50):.1f}, 90th percentile {pct(lengths, 90):.0f} steps; "
          f"{100 * lengths[lengths >= LONG].sum() / max(lengths.sum(), 1):.0f} % of their object-steps in episodes of {LONG}+ "
          "steps, which end: " + ", ".join(f"{k} {v}" for k, v in long_ends.items()))


if __name__ == "__main__":
    n, seeds, s = from_argv(sys.argv[1:])
    report([simulate(s, n, seed).trajectory for seed in seeds], n, seeds)
