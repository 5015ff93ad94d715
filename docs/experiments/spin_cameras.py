"""Session 19: could cameras that just spin in azimuth keep the objects tracked? (docs/tracking.md,
"Spinning cameras are no shortcut").

    python spin_cameras.py N

Offline, on the true world of seeds 0–3 (`camcoord_rs.sim.world.PaperWorld`, 1000 steps): both
cameras turn in azimuth at the full rate (reversing with the full acceleration before ±5π) at
fixed or alternating elevation offsets; an object is sighted when SPEC §4's box test has it in
view, and its λ_max follows from the sighting times alone (the filter's covariance does not depend
on the measured values). Prints, per elevation schedule, the metric per seed, the share of steps
with every object tracked, of object-steps tracked and of object-steps in some camera's view.
"""

import sys

import numpy as np

from camcoord_rs._numpy.kalman import process_noise, transition
from camcoord_rs.scenario import load_scenario, paper_scenario_path
from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.sim.world import PaperWorld

FIRST, STEPS, SEEDS, REVOLUTION = 200, 1000, range(4), 31


def spin_angles(steps, dt, phis, rate=10.0, acc=100.0, limit=5 * np.pi - 0.05, start=0.0, direction=1.0,
                phi_period=None):
    """(steps, 2) offsets: θ at ±rate, braking with ±acc to turn back before ±limit; φ steps
    through ``phis`` every ``phi_period`` steps (fixed at phis[0] without one)."""
    th, v = start, direction * rate
    out = np.empty((steps, 2))
    brake = rate * rate / (2 * acc)
    for t in range(steps):
        out[t] = phis[(t // phi_period) % len(phis)] if phi_period else phis[0], th
        heading_out = np.sign(v) == np.sign(th)
        target = -np.sign(th) * rate if heading_out and abs(th) >= limit - brake else np.sign(v) * rate
        dv = np.clip(target - v, -acc * dt, acc * dt)
        th += v * dt + 0.5 * dv * dt
        v += dv
    return out


def run(n, seed, schedules):
    s = load_scenario(paper_scenario_path())
    w = PaperWorld(s, n, seed)
    f1, q1 = transition(s.dt)[:3, :3], process_noise(s.dt, s.accel_noise_var)[:3, :3]  # one axis: all alike
    cov = np.tile(np.eye(3) * s.initial_var, (n, 1, 1))
    angles = np.stack([spin_angles(STEPS, s.dt, *a) for a in schedules], axis=1)  # (steps, m, 2)
    lam, seen_all = np.empty((STEPS, n)), np.empty((STEPS, n), bool)
    for t in range(STEPS):
        respawned = w.step()
        cov = f1 @ cov @ f1.T + q1
        cov[respawned] = np.eye(3) * s.initial_var
        lam[t] = cov[:, 0, 0]
        _, seen, _ = w.observe(angles[t])
        seen_all[t] = seen
        c = cov[seen]
        gain = c[:, :, 0] / (c[:, 0, 0] + s.meas_var)[:, None]
        cov[seen] = c - gain[:, :, None] * c[:, 0, None, :]
    window = lam[FIRST:]
    worst = window.max(axis=1)
    return np.percentile(worst, 95), (worst <= TRACKED).mean(), (window <= TRACKED).mean(), seen_all[FIRST:].mean()


n = int(sys.argv[1])
for name, a, b, period in [("0.065 / 0.065", [0.065], [0.065], None), ("0.065 / 0.19", [0.065], [0.19], None),
                           ("0.13 / 0.13", [0.13], [0.13], None),
                           ("alternating 0.065, 0.19", [0.065, 0.19], [0.19, 0.065], REVOLUTION),
                           ("alternating 0.065, 0.19, 0.32", [0.065, 0.19, 0.32], [0.32, 0.065, 0.19], REVOLUTION)]:
    rows = np.array([run(n, seed, [(a, 10.0, 100.0, 5 * np.pi - 0.05, 0.0, 1.0, period),
                                   (b, 10.0, 100.0, 5 * np.pi - 0.05, 1.0, -1.0, period)]) for seed in SEEDS])
    print(f"elevations {name:30s} metric {' '.join(f'{x:.3g}' for x in rows[:, 0])}, steps all tracked "
          f"{100 * rows[:, 1].mean():.1f} %, object-steps tracked {100 * rows[:, 2].mean():.1f} %, "
          f"in view {100 * rows[:, 3].mean():.2f} %")
