"""Session 20: does looking twice pay? (docs/tracking-history.md, "Looks put off, cycle after cycle")

    python burst_period.py [B ...]

For bursts of B consecutive sightings (default 1 2 3 5 8 12), the longest period G (steps from
one burst's start to the next) that keeps λ_max of the a-priori position covariance at or below
10 in the periodic steady state, with the paper scenario's filter (Δt 0.02, acceleration noise
variance 0.1, measurement variance 0.001); and G / B, the objects one camera could keep per step
it spends looking. B = 1 is ``camcoord_rs.revisit_period``.
"""

import sys

import numpy as np

from camcoord_rs._numpy import kalman as K
from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.tracking import POSITION

DT, ACCEL_NOISE_VAR, MEAS_VAR, CYCLES = 0.02, 0.1, 1e-3, 60
F, Q = K.transition(DT), K.process_noise(DT, ACCEL_NOISE_VAR)


def peak(period, burst):
    """λ_max peak over the last few of CYCLES periods (the steady state) with the last ``burst``
    steps of every period sighted."""
    mean, cov = np.zeros((1, 9)), np.eye(9)[None]
    seen, z, top = np.ones(1, dtype=bool), np.zeros((1, 3)), 0.0
    for c in range(CYCLES):
        for t in range(period):
            mean, cov = K.predict(mean, cov, F, Q)
            if c >= CYCLES - 4:
                top = max(top, float(K.lambda_max(cov[:, POSITION[:, None], POSITION[None, :]])[0]))
            if t >= period - burst:
                mean, cov = K.update(mean, cov, seen, z, MEAS_VAR)
    return top


for burst in [int(b) for b in sys.argv[1:]] or [1, 2, 3, 5, 8, 12]:
    good, bad = burst, 4000  # a period of `burst` steps sights every step
    while bad - good > 1:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if peak(mid, burst) <= TRACKED else (good, mid)
    print(f"burst {burst:2d}: longest period {good} steps, {good / burst:.1f} objects per camera-step looking")
