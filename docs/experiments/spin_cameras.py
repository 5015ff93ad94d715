"""Session 19: could cameras that just spin in azimuth keep the objects tracked? (docs/tracking-history.md,
"Spinning cameras are no shortcut").

    python spin_cameras.py N

Offline, on the true world of seeds 0–3 (`camcoord_rs.sim.world.PaperWorld`, 1000 steps): both
cameras turn in azimuth at the full rate (reversing with the full acceleration before ±5π) at
fixed or alternating elevation offsets; an object is sighted when SPEC §4's box test has it in
view and its filter (`KalmanBank`, as in the closed loop) is updated, so λ_max follows from the
sighting times alone. Prints, per elevation schedule, the metric per seed, the share of steps
with every object tracked, of object-steps tracked and of object-steps in some camera's view.
"""

import sys

import numpy as np

from camcoord_rs.scenario import load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.sim.world import PaperWorld
from camcoord_rs.tracking import KalmanBank, lambda_max

FIRST, STEPS, SEEDS, REVOLUTION, BRAKE_MARGIN = 200, 1000, range(4), 31, 0.05
SCENARIO = load_scenario(paper_scenario_path())


def spin_angles(phis, start, direction, phi_period=None, s=SCENARIO):
    """(STEPS, 2) offsets: θ at the scenario's full rate, braking with its full acceleration to turn
    back before its angle bound; φ steps through ``phis`` every ``phi_period`` steps (fixed at
    phis[0] without one)."""
    rate, acc, limit = s.rate_limit, s.accel_limit, s.angle_limit - BRAKE_MARGIN
    th, v = start, direction * rate
    out = np.empty((STEPS, 2))
    brake = rate * rate / (2 * acc)
    for t in range(STEPS):
        out[t] = phis[(t // phi_period) % len(phis)] if phi_period else phis[0], th
        heading_out = np.sign(v) == np.sign(th)
        target = -np.sign(th) * rate if heading_out and abs(th) >= limit - brake else np.sign(v) * rate
        dv = np.clip(target - v, -acc * s.dt, acc * s.dt)
        th += v * s.dt + 0.5 * dv * s.dt
        v += dv
    return out


def run(n, seed, angles, s=SCENARIO):
    """Metric, share of steps all tracked, of object-steps tracked and of object-steps in view, for
    the cameras' scripted ``angles`` (STEPS, m, 2); the filters as the closed loop keeps them."""
    w = PaperWorld(s, n, seed)
    p0 = np.tile(s.initial_var * np.eye(9), (n, 1, 1))
    bank = KalmanBank(w.states, p0, s.dt, s.accel_noise_var, s.meas_var)
    lam, seen_all = np.empty((STEPS, n)), np.empty((STEPS, n), bool)
    for t in range(STEPS):
        respawned = w.step()
        bank.predict()
        if respawned.any():
            idx = np.flatnonzero(respawned)
            bank.reset(idx, w.states[idx], p0[idx])
        lam[t] = lambda_max(bank.position_covs)
        _, seen_all[t], z = w.observe(angles[t])
        bank.update(seen_all[t], z)
    window = lam[FIRST:]
    worst = window.max(axis=1)
    return np.percentile(worst, 95), (worst <= TRACKED).mean(), (window <= TRACKED).mean(), seen_all[FIRST:].mean()


n = int(sys.argv[1])
for name, a, b, period in [("0.065 / 0.065", [0.065], [0.065], None), ("0.065 / 0.19", [0.065], [0.19], None),
                           ("0.13 / 0.13", [0.13], [0.13], None),
                           ("alternating 0.065, 0.19", [0.065, 0.19], [0.19, 0.065], REVOLUTION),
                           ("alternating 0.065, 0.19, 0.32", [0.065, 0.19, 0.32], [0.32, 0.065, 0.19], REVOLUTION)]:
    angles = np.stack([spin_angles(a, 0.0, 1.0, period), spin_angles(b, 1.0, -1.0, period)], axis=1)
    rows = np.array([run(n, seed, angles) for seed in SEEDS])
    print(f"elevations {name:30s} metric {' '.join(f'{x:.3g}' for x in rows[:, 0])}, steps all tracked "
          f"{100 * rows[:, 1].mean():.1f} %, object-steps tracked {100 * rows[:, 2].mean():.1f} %, "
          f"in view {100 * rows[:, 3].mean():.2f} %")
