"""Session 13: where losses start by the object's angle from a camera's vertical, which axis the
missed looks miss on, how retries after a miss fare, and planner variants that were tried and
not shipped (docs/tracking-history.md, "Misses at the poles").

    python pole_losses.py N SEEDS [--variant due[:F[:L]]|missed[:F]|truth|least[:X]|leastsig[:X]|steep[:A]] [--budget X] [--set planner.KEY=VALUE ...]

e.g. ``python pole_losses.py 20 0,1,2,3,4,5,6,7`` (the defaults: near objects measured by their
horizontal distance, 50 m) and ``... --set planner.near_measure=distance --set
planner.near_distance=100`` (session 12's weighing, the baseline of the variants). Runs `camcoord_rs.experiment.simulate`
(improved mode, real time, 1000 steps) per seed and prints, over steps 200–1000: the capacity
rows (median metric, steps all tracked, object-steps tracked); loss onsets per 1000 tracked
object-steps by the true angle between the object and the nearer camera's vertical axis (nadir or
zenith, where the azimuth of SPEC §4's box test is ill-conditioned); and the looks at predicted
means of tracked objects unseen for >= 20 steps: hit rate at the first try and after a missed look
(no sighting in between), and for the first-try misses the axis on which the object lay outside
the camera's view.

Variants (patched here, not package options):
  due:F:L     objects tracked now (λ_max <= L) whose forecast crosses L within the horizon weigh
              F× (every target of theirs); F 10 and L 10 unless given
  missed:F    an object with a missed look at its mean since its last sighting is planned with λ_max
              and position covariance ×F (margins, search, sweeps and weights); F 3 unless given
  truth       a diagnostic: the clairvoyant planner (true future positions) but with the real
              planner's σ-margins from the filters (no search or sweep points)
  steep:A     session 16: every look weighs 1 + A·min(1, (λ_eff/10)²) times more, λ_eff the λ_max
              (times the near factor) it is weighed by; A 2 unless given
  least:X     session 14: search the least uncertain lost objects first (smallest λ_max), not the
              most uncertain, skipping those above X half views of angular σ (none unless given);
              leastsig:X the same ranked by angular σ (√λ_max over the distance)

--budget X (session 15, a diagnostic): every cycle gets X times its real-time budget (e·Δt) of
wall time, the world unchanged: what more computing per cycle would give.
"""

import sys
from dataclasses import replace

import numpy as np

import camcoord_rs.horizon as H
import camcoord_rs.policy as POL
from camcoord_rs.experiment import simulate
from camcoord_rs.geometry import local_angles, wrap_angle
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.sim.world import PaperWorld

FIRST, RETRY_GAP = 200, 20
POLES = [0, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, np.pi / 2 + 1e-9]

args = sys.argv[1:]
variant, spec = None, "none"
if "--variant" in args:
    i = args.index("--variant")
    spec = args[i + 1]
    variant, *params = spec.split(":")
    params = [float(x) for x in params]
    del args[i:i + 2]
budget_factor = 1.0
if "--budget" in args:
    i = args.index("--budget")
    budget_factor = float(args[i + 1])
    del args[i:i + 2]
if budget_factor != 1.0:
    original_init = H.RecedingHorizon.__init__

    def scaled_init(self, *a, **k):
        original_init(self, *a, **k)
        self.plan_options["time_limit"] *= budget_factor  # the real-time budget e·Δt (realtime=True)
    H.RecedingHorizon.__init__ = scaled_init
n, seeds = int(args[0]), [int(s) for s in args[1].split(",")]
overrides = [a for a in args[2:] if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), overrides), realtime=True, mode="improved",
            steps=1000)

original_inputs = H.cycle_inputs
if variant == "due":
    boost, due_lambda = (params + [10.0, 10.0][len(params):])[:2]

    def due_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None):
        out = original_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved)
        p = positions.shape[1] - POL.forecast_steps(mode, 0, policy)
        due = (lam[:, 0] <= due_lambda) & (lam[:, p - 1] > due_lambda)
        out["weights"] = out["weights"] * np.where(due[out["targets"].objects], boost, 1.0)[:, None]
        return out
    H.cycle_inputs = due_inputs
elif variant == "missed":
    inflation = params[0] if params else 3.0
    MISSED = {}

    def update(self, mask, z, _update=H.RecedingHorizon.update):
        missed = MISSED.setdefault(id(self), np.zeros(self.bank.n, dtype=bool))
        missed |= self.planned_looks(means_only=True) & ~mask
        missed &= ~mask & ~self.bank.unobserved  # a sighting, or a restart (respawn), clears it
        _update(self, mask, z)
    H.RecedingHorizon.update = update

    def missed_inputs(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None):
        missed = next(iter(MISSED.values()), np.zeros(lam.shape[0], dtype=bool))  # this seed's loop
        lam, pos_cov = lam.copy(), pos_cov.copy()
        lam[missed] *= inflation
        pos_cov[missed] *= inflation
        return original_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved)
    H.cycle_inputs = missed_inputs
elif variant == "truth":
    H.clairvoyant_policy = lambda policy: replace(policy or POL.ImprovedPolicy(), search_spread=0.0, sweep_step=0.0)
    s = replace(s, clairvoyant=True)
elif variant in ("least", "leastsig"):
    hopeless = params[0] if params else np.inf
    original_search = POL.search_targets

    def search_in_order(rig, positions, pos_cov, lam, execute, spread, threshold, max_searched, camera_positions=None):
        # every lost object's points, most uncertain first, then keep max_searched of them in
        # this variant's order: least uncertain first (λ_max, or leastsig: √λ_max / distance),
        # none above `hopeless` half views
        n, p = positions.shape[:2]
        every = original_search(rig, positions, pos_cov, lam, execute, spread, threshold, n, camera_positions)
        if every.searched.size == 0 or max_searched == 0:
            return every
        sigma = POL._lost_sigma(rig, positions, lam, execute, camera_positions)[every.searched]
        key = sigma if variant == "leastsig" else lam[every.searched, POL._middle_executed_step(execute, p)]
        order = np.argsort(key, kind="stable")
        order = order[sigma[order] <= hopeless * 0.5 * rig.fov.min()]
        chosen = every.searched[order[:max_searched]]
        rows = np.concatenate([np.arange(n), n + np.flatnonzero(np.isin(np.repeat(every.searched, 6), chosen))])
        share = every.share[rows].copy()
        share[np.setdiff1d(every.searched, chosen)] = 1.0  # objects not searched after all: their mean only
        return POL.SearchTargets(every.positions[rows], every.objects[rows], share, chosen)
    POL.search_targets = search_in_order
elif variant == "steep":
    factor = params[0] if params else 2.0
    original_weights = POL.executed_weights

    def steep_weights(lam, execute, late_weight, cap=np.inf, curve="linear", scale=1.0, decay=0.0):
        w = original_weights(lam, execute, late_weight, cap, curve, scale, decay)
        return w * (1.0 + factor * np.minimum(1.0, (np.maximum(lam, 0.0) / TRACKED) ** 2))
    POL.executed_weights = steep_weights
elif variant is not None:
    sys.exit(f"--variant: one of due, missed, truth, least, leastsig, steep, got {variant!r}")

metrics, steps_share, object_share = [], [], []
onsets, tracked_steps = np.zeros(len(POLES) - 1), np.zeros(len(POLES) - 1)
first, retry, miss_axis = [0, 0], [0, 0], np.zeros(2, dtype=int)
distinct, at_points = [], [0, 0]  # objects seen per 15-step cycle; look-steps at search/sweep points, their hits
for seed in seeds:
    if variant == "missed":
        MISSED.clear()
    r = simulate(s, n, seed)
    T = r.trajectory
    rig = PaperWorld(s, n, seed).rig  # the run's cameras (the world draws them from the seed)
    lam, seen, respawned, at_mean = T["lambda_max"], T["observed"], T["respawned"], T["planned_at_mean"]
    points = T["planned"][FIRST:] & ~at_mean[FIRST:]
    at_points[0] += points.sum()
    at_points[1] += (points & seen[FIRST:]).sum()
    distinct += [seen[c:c + s.execute].any(axis=0).sum() for c in range(FIRST, lam.shape[0] - s.execute + 1, s.execute)]
    worst = lam[FIRST:].max(axis=1)
    metrics.append(np.percentile(worst, 95))
    steps_share.append((worst <= TRACKED).mean())
    object_share.append((lam[FIRST:] <= TRACKED).mean())
    delta = T["true_pos"][:, :, None, :] - T["camera_positions"][None, None]  # (S, n, m, 3)
    pole = np.arctan2(np.hypot(delta[..., 0], delta[..., 2]), np.abs(delta[..., 1])).min(axis=2)
    was = lam[FIRST - 1:-1] <= TRACKED
    band = np.digitize(pole[FIRST:], POLES) - 1
    for b in range(len(POLES) - 1):
        tracked_steps[b] += (was & (band == b)).sum()
        onsets[b] += (was & (band == b) & (lam[FIRST:] > TRACKED)).sum()
    # Looks at the means: runs of consecutive planned steps; a look hits if the object is seen
    # during it or the step after.
    half = 0.5 * np.asarray(T["fov"])
    for j in range(n):
        last_seen, missed, t = 0, False, 0  # last sighting (or spawn) before t; a look missed since
        while t < lam.shape[0]:
            if respawned[t, j]:
                last_seen, missed = t, False
            if not at_mean[t, j]:
                if seen[t, j]:
                    last_seen, missed = t, False
                t += 1
                continue
            u = t
            while u + 1 < lam.shape[0] and at_mean[u + 1, j]:
                u += 1
            hit = seen[t:u + 2, j].any()
            if t >= FIRST and lam[t, j] <= TRACKED and t - last_seen >= RETRY_GAP:
                tally = retry if missed else first
                tally[0] += 1
                tally[1] += hit
                if not hit and not missed:
                    # the object's angles from each camera against where the camera pointed, at the
                    # look's first step, in half views per axis
                    true = local_angles(rig, T["true_pos"][t:t + 1, j:j + 1])[:, 0, 0]  # (m, 2)
                    off = np.abs(wrap_angle(true - T["camera_angles"][t])) / half
                    i = off.max(axis=1).argmin()  # the camera that came closest
                    miss_axis[off[i].argmax()] += 1
            if hit:
                last_seen, missed = t + int(np.flatnonzero(seen[t:u + 2, j])[-1]), False
            else:
                missed = True
            t = u + 1
    print(f"seed {seed} done", flush=True)

metrics = np.array(metrics)
print(f"{n} objects, seeds {seeds}, variant {spec}, {' '.join(overrides) or 'defaults'}"
      + (f", budget ×{budget_factor:g}" if budget_factor != 1.0 else ""))
print(f"median metric {np.median(metrics):.3g} ({int((metrics <= TRACKED).sum())}/{metrics.size} tracked), "
      f"steps all tracked {np.mean(steps_share):.1%} (mean), object-steps tracked {np.mean(object_share):.2%} (mean; "
      + " ".join(f"{x:.3f}" for x in object_share) + ")")
print("| angle from the vertical (rad) | tracked object-steps | loss onsets | per 1000 |")
print("|---|---:|---:|---:|")
for b in range(len(POLES) - 1):
    print(f"| {POLES[b]:.1f}–{min(POLES[b + 1], np.pi / 2):.1f} | {tracked_steps[b]:.0f} | {onsets[b]:.0f} | "
          f"{1000 * onsets[b] / max(tracked_steps[b], 1):.2f} |")
print(f"looks at the mean, tracked objects unseen >= {RETRY_GAP} steps: first try {first[0]} (hit {first[1] / max(first[0], 1):.3f}), "
      f"after a miss {retry[0]} (hit {retry[1] / max(retry[0], 1):.3f}); first-try misses outside the view in "
      f"elevation {miss_axis[0]}, azimuth {miss_axis[1]}")
print(f"distinct objects seen per {s.execute}-step cycle {np.mean(distinct):.2f}; planned look-steps at search or sweep "
      f"points {at_points[0]}, of them seen {at_points[1] / max(at_points[0], 1):.2f}")
