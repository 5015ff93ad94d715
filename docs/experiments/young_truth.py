"""Session 11 diagnostic: how much would finding young objects give? (docs/tracking-history.md, "Looks on
the edge").

    python young_truth.py N SEED [--boost B] [--set planner.KEY=VALUE ...]

The improved mode's closed loop (real time, 1000 steps unless ``--set run.steps=...``), except that
objects not seen since their spawn are planned on their true future positions, as the clairvoyant
planner plans every object: no sweep, search points or σ-margins for them, their looks weighed by
their filters' λ_max as usual. Every other object is planned on its estimate. Prints one JSON line:
the share of steps from step 200 on with every object tracked and of object-steps tracked. A
diagnostic: no real system knows where an unseen object is. With ``--boost B`` no truth is used: the
young objects' looks (their means and sweep points) only weigh B times more.
"""

import json
import sys
from dataclasses import replace

import numpy as np

import camcoord_rs.horizon as horizon
from camcoord_rs.policy import executed_weights
from camcoord_rs.scenario import apply_overrides, load_scenario, paper_scenario_path
from camcoord_rs.sim.world import PaperWorld
from camcoord_rs.tracking import KalmanBank, lambda_max

n, seed = int(sys.argv[1]), int(sys.argv[2])
args = sys.argv[3:]
boost = None
if "--boost" in args:
    at = args.index("--boost")
    boost = float(args[at + 1])
    args = args[:at] + args[at + 2:]
overrides = [a for a in args if a != "--set"]
s = replace(apply_overrides(load_scenario(paper_scenario_path()), ["run.steps=1000", *overrides]), realtime=True,
            mode="improved")
world = PaperWorld(s, n, seed)
p0 = s.initial_var * np.eye(9)
bank = KalmanBank(world.states, np.tile(p0, (n, 1, 1)), s.dt, s.accel_noise_var, s.meas_var)
young = np.ones(n, dtype=bool)  # the initial objects start like spawns (true state, P₀ = I₉)

original_inputs = horizon.cycle_inputs


def inputs_with_young_truth(mode, rig, positions, pos_cov, lam, execute, policy=None, backend="rust", unobserved=None):
    if not young.any():
        return original_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved)
    if boost is not None:
        out = original_inputs(mode, rig, positions, pos_cov, lam, execute, policy, backend, unobserved)
        out["weights"][young[out["targets"].objects]] *= boost
        return out
    positions = positions.copy()
    positions[young] = world.future_positions(positions.shape[1])[young]
    certain = lam.copy()
    certain[young] = 1e-9  # no sweep, search or margin for them ...
    out = original_inputs(mode, rig, positions, pos_cov, certain, execute, policy, backend, unobserved)
    pol = policy or horizon.ImprovedPolicy()
    w = executed_weights(lam[:, lam.shape[1] - positions.shape[1]:][:, :out["weights"].shape[1]], execute,
                         pol.late_weight, pol.weight_cap, pol.weight_curve, pol.weight_scale, pol.weight_decay)
    rows = np.flatnonzero(young[out["targets"].objects])  # ... but their usual weights
    out["weights"][rows] = np.maximum(w[out["targets"].objects[rows]], 1e-12)
    return out


horizon.cycle_inputs = inputs_with_young_truth
ctrl = horizon.RecedingHorizon(world.rig, bank, s.dt, s.horizon, s.execute, realtime=True, mode="improved",
                               policy=s.policy, reach=s.reach)
lam_series = []
for t in range(1, s.steps + 1):
    cmd = ctrl.next_command()
    respawned = world.step()
    ctrl.predict()
    if respawned.any():
        idx = np.flatnonzero(respawned)
        bank.reset(idx, world.states[idx], np.tile(p0, (idx.size, 1, 1)))
        young[idx] = True
    lam_series.append(lambda_max(bank.position_covs))
    _, seen, z = world.observe(cmd.angles)
    young &= ~seen
    ctrl.update(seen, z)
lam = np.array(lam_series)[199:]
worst = lam.max(axis=1)
print(json.dumps({"objects": n, "seed": seed, "metric": float(np.percentile(worst, 95)),
                  "tracked_steps": float(np.mean(worst <= 10)), "tracked_objects": float(np.mean(lam <= 10))}))
