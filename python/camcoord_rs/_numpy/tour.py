"""Pure-Python twin of ``rust/src/tour.rs``: a tour of the cameras across planning cycles.

The same arithmetic in the same order as the Rust kernel, so both return the same tour. Scalar
Python throughout, as the or-opt search is sequential (each move depends on the last) and calls
the slew timing thousands of times a cycle, where NumPy's per-call cost would dominate.
"""

from __future__ import annotations

import math

import numpy as np


def axis_time(d, v0, rate, acc, tol):
    """Time (s) for one axis to come within ``tol`` of a displacement ``d`` from rate ``v0``, at
    full speed through it (the final rate is free), and the axis's rate on arrival."""
    if abs(d) <= tol:
        return 0.0, v0
    sign = 1.0 if d > 0 else -1.0
    d, v0 = abs(d) - tol, max(min(sign * v0, rate), -rate)
    t0 = 0.0
    if v0 < 0:  # moving away: stop first, then the way back is longer
        t0, d, v0 = -v0 / acc, d + v0 * v0 / (2 * acc), 0.0
    s1 = (rate * rate - v0 * v0) / (2 * acc)
    if s1 >= d:
        v = math.sqrt(v0 * v0 + 2 * acc * d)
        return t0 + (v - v0) / acc, sign * v
    return t0 + (rate - v0) / acc + (d - s1) / rate, sign * rate


class _Tour:
    def __init__(self, angles, due, start_angles, start_rates, rate, acc, tol, dt):
        self.angles = angles  # nested lists (m, n, T, 2)
        self.due = due
        self.start_state = [(list(a), list(r)) for a, r in zip(start_angles, start_rates)]
        self.cameras = list(zip(rate, acc, tol))
        self.dt = dt
        self.steps = len(angles[0][0]) if angles and angles[0] else 0

    def leg(self, i, state, to):
        (frm, rates), (rate, acc, tol) = state, self.cameras[i]
        worst, out = 0.0, []
        for a in range(2):
            d = to[a] - frm[a]
            if a == 1:
                d = (d + math.pi) % (2 * math.pi) - math.pi
            t, v = axis_time(d, rates[a], rate[a], acc[a], tol[a])
            worst, out = max(worst, t), out + [v]
        return math.ceil(worst / self.dt - 1e-9), (to, out)

    def arrive(self, i, t, state, j):
        track, last = self.angles[i][j], self.steps - 1
        k = min(t, last)
        for _ in range(2):
            k = min(t + self.leg(i, state, track[k])[0], last)
        s, after = self.leg(i, state, track[k])
        arrive = t + s
        return arrive, (track[min(arrive, last)], after[1])

    def timed(self, i, seq):
        t, state, late, out = 0, self.start_state[i], 0.0, []
        for j in seq:
            arrive, state = self.arrive(i, t, state, j)
            out.append(arrive)
            late += max(arrive - self.due[j], 0) + 1e-3 * arrive
            t = arrive + 1
        return out, late

    def deadline_order(self, todo):
        m = len(self.cameras)
        free, state, seqs = [0] * m, list(self.start_state), [[] for _ in range(m)]
        for j in sorted((j for j in range(len(todo)) if todo[j]), key=lambda j: self.due[j]):
            if min(free) >= self.steps:
                break
            met = [self.arrive(i, free[i], state[i], j) for i in range(m)]
            i = min(range(m), key=lambda i: met[i][0])  # the camera there first
            seqs[i].append(j)
            free[i], state[i] = met[i][0] + 1, met[i][1]
        return seqs

    def improve(self, seqs, sweeps):
        cost = [self.timed(i, s)[1] for i, s in enumerate(seqs)]
        for _ in range(sweeps):
            moved = False
            for x in [j for s in seqs for j in s]:
                src = next(i for i, s in enumerate(seqs) if x in s)
                without = [j for j in seqs[src] if j != x]
                base = self.timed(src, without)[1]
                best = (cost[src], None)  # x where it is
                for dst in range(len(seqs)):
                    rest = without if dst == src else seqs[dst]
                    for pos in range(len(rest) + 1):
                        trial = rest[:pos] + [x] + rest[pos:]
                        c = self.timed(dst, trial)[1]
                        # against src's cost now: src and dst after the move, less dst's cost now
                        total = c if dst == src else c + base - cost[dst]
                        if total < best[0] - 1e-9:
                            best = (total, (dst, trial, c))
                if best[1] is not None:
                    dst, trial, c = best[1]
                    if dst != src:
                        seqs[src], cost[src] = without, base
                    seqs[dst], cost[dst] = trial, c
                    moved = True
            if not moved:
                break


def tour_arrivals(angles, due, todo, start_angles, start_rates, rate, acc, tol, dt, sweeps):
    """(n,) int64: the step at which the tour reaches each object, −1 where it does not; the
    arguments as ``_core.tour_arrivals`` takes them (see ``rust/src/tour.rs``)."""
    angles = np.asarray(angles, dtype=np.float64)
    n = angles.shape[1]
    due = [int(d) for d in np.asarray(due)]
    tour = _Tour(
        angles.tolist(),
        due,
        np.asarray(start_angles, dtype=float).tolist(),
        np.asarray(start_rates, dtype=float).tolist(),
        np.asarray(rate, dtype=float).tolist(),
        np.asarray(acc, dtype=float).tolist(),
        np.asarray(tol, dtype=float).tolist(),
        float(dt),
    )
    seqs = tour.deadline_order([bool(t) for t in np.asarray(todo)])
    if sweeps > 0:
        tour.improve(seqs, int(sweeps))
    reach = np.full(n, -1, dtype=np.int64)
    for i, s in enumerate(seqs):
        reach[s] = tour.timed(i, s)[0]
    return reach
