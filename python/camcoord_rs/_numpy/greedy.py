"""NumPy twin of ``rust/src/greedy.rs``: the greedy starting plan.

The greedy is sequential by nature (each look decides where the camera is for the next), so
the twin loops over cameras, greedy picks and, inside the fastest-trajectory recursion, steps;
the scan for the best look is vectorised over objects and steps. The arithmetic follows the
Rust kernel operation by operation, so both make the same picks.
"""

from __future__ import annotations

import numpy as np

#: As ``greedy::BISECTIONS``.
BISECTIONS = 48


def _extreme(direction, x, v, a_fixed, k0, p, dt, lim):
    """Accelerations and angles (p,) of the fastest trajectory toward ``direction`` from step k0
    that can still stop before the angle bound ahead (as ``greedy::extreme``)."""
    (x_lo, x_hi), (v_lo, v_hi), (a_lo, a_hi) = lim
    acc = np.zeros(p)
    xs = np.zeros(p)
    xs[k0] = x
    ok = True
    if direction > 0:
        bound, v_max, a_up, a_down = x_hi, v_hi, a_hi, a_lo
    else:
        bound, v_max, a_up, a_down = -x_lo, -v_lo, -a_lo, -a_hi
    for k in range(k0, p):
        if k == k0 and a_fixed is not None:
            a = a_fixed
        else:
            x_s, v_s = direction * x, direction * v

            def stops(a):
                x1, v1 = x_s + dt * v_s + 0.5 * dt * dt * a, v_s + dt * a
                if v1 <= 0.0:
                    run_out = 0.0
                elif a_down < 0.0:
                    run_out = v1 * dt + v1 * v1 / (-2.0 * a_down)
                else:
                    run_out = np.inf
                return x1 + run_out <= bound

            top = max(min(a_up, (v_max - v_s) / dt), a_down)
            if stops(top):
                a_s = top
            elif not stops(a_down):
                a_s = a_down
            else:
                lo, hi = a_down, top
                for _ in range(BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    if stops(mid):
                        lo = mid
                    else:
                        hi = mid
                a_s = lo
            a = direction * a_s
        acc[k] = a
        if k + 1 < p:
            x = x + (dt * v + 0.5 * dt * dt * a)
            v = v + dt * a
            xs[k + 1] = x
            ok = ok and x_lo <= x <= x_hi
    return acc, xs, ok


MASK64 = (1 << 64) - 1


class SplitMix64:
    """The Rust kernel's generator (``greedy::next_u64``), bit for bit."""

    def __init__(self, seed: int):
        self.state = seed & MASK64

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def uniform(self) -> float:
        return (self.next_u64() >> 11) / float(1 << 53)


def greedy_best(
    angles,
    allowed,
    half,
    weights,
    bounds,
    initial,
    dt,
    wait_penalty,
    reverse,
    restarts,
    alpha,
    seed,
    max_seconds=float("inf"),
) -> np.ndarray:
    """Best of the deterministic pass and ``restarts`` randomised ones, the restarts cut short
    after ``max_seconds`` (see ``greedy::greedy_best``)."""
    import time

    started = time.perf_counter()
    best = greedy_plan(angles, allowed, half, weights, bounds, initial, dt, wait_penalty, reverse)
    rng = SplitMix64(seed)
    for _ in range(restarts):
        if time.perf_counter() - started > max_seconds:
            break
        penalty = 0.4 * rng.uniform()
        rev = rng.uniform() < 0.5
        cand = greedy_plan(angles, allowed, half, weights, bounds, initial, dt, penalty, rev, (rng, alpha))
        if cand[1] > best[1]:
            best = cand
    return best[0]


#: As ``greedy::PASSING_CANDIDATES``.
PASSING_CANDIDATES = 8


def _segment_mix(target_angles, lo, hi):
    """(C, 2) mixes λ of the extremes reaching the angles nearest ``target_angles`` (C, 2) within
    [lo, hi] (C, 2), as ``greedy::segment_mix``."""
    span = hi - lo
    target = np.minimum(np.maximum(target_angles, lo), hi)
    return np.where(span > 0, np.clip((target - lo) / np.where(span > 0, span, 1.0), 0.0, 1.0), 0.5)


def _passing(o, h, allowed, weights, pays, cand, k0, kc, mix, lo, hi):
    """(C, n) what each candidate's segment earns from every other object that still ``pays``:
    its best weight among the steps of (k0, kc] it is in view (0 if none), as ``greedy::passing_gain``."""
    p = o.shape[1]
    x = (1.0 - mix[:, None, :]) * lo[None, :, :] + mix[:, None, :] * hi[None, :, :]  # (C, p, 2) camera angles
    inside = np.all(np.abs(o[None, :, :, :] - x[:, None, :, :]) <= h[None], axis=-1) & allowed[None]  # (C, n, p)
    steps = np.arange(p)
    inside &= ((steps > k0)[None, :] & (steps[None, :] <= kc[:, None]))[:, None, :]
    inside &= pays[None, :, None]
    inside[np.arange(cand.size), cand, :] = False
    return np.where(inside, weights[None], 0.0).max(axis=2, initial=0.0)


def greedy_plan(angles, allowed, half, weights, bounds, initial, dt, wait_penalty, reverse, random=None):
    """One greedy pass: accelerations (m, p, 2) and the weight its segments earn (targeted looks
    and the objects passed over on the way)."""
    m, n, p, _ = angles.shape
    out = np.zeros((m, p, 2))
    earned = 0.0
    paid = np.zeros(n, dtype=bool)  # objects a look of the plan already pays for
    steps = np.arange(p)
    for i in range(m - 1, -1, -1) if reverse else range(m):
        lim = [[tuple(bounds[i, q, axis]) for q in range(3)] for axis in range(2)]
        x = [initial[i, 0, 0], initial[i, 0, 1]]
        v = [initial[i, 1, 0], initial[i, 1, 1]]
        k0 = 0
        while True:
            ext = [[None, None], [None, None]]
            ok = True
            for axis in range(2):
                a_fixed = initial[i, 2, axis] if k0 == 0 else None
                for side, direction in ((0, -1.0), (1, 1.0)):
                    acc, xs, good = _extreme(direction, x[axis], v[axis], a_fixed, k0, p, dt, lim[axis])
                    ext[axis][side] = (acc, xs)
                    ok = ok and good
            if not ok:
                break
            o, h = angles[i], half[i]  # (n, p, 2)
            lo = np.stack([ext[0][0][1], ext[1][0][1]], axis=-1)  # (p, 2)
            hi = np.stack([ext[0][1][1], ext[1][1][1]], axis=-1)
            reach = np.all((o - h <= hi[None]) & (o + h >= lo[None]), axis=-1) & allowed[i]
            reach &= (steps > k0)[None, :] & (~paid)[:, None]
            has = reach.any(axis=1)
            if not has.any():
                break
            first = np.argmax(reach, axis=1)  # earliest reachable step per object
            cand = np.flatnonzero(has)
            score = weights[cand, first[cand]] / (1.0 + wait_penalty * (first[cand] - k0))
            # the best few looks (stable: ties keep object order) are scored with what they pass over
            order = np.argsort(-score, kind="stable")[:PASSING_CANDIDATES]
            cand = cand[order]
            kc = first[cand]
            mix = _segment_mix(angles[i, cand, kc], lo[kc], hi[kc])  # (C, 2)
            passing = _passing(o, h, allowed[i], weights, ~paid, cand, k0, kc, mix, lo, hi)  # (C, n)
            gain = weights[cand, kc] + np.cumsum(passing, axis=1)[:, -1]  # sequential sum, as in Rust
            score = gain / (1.0 + wait_penalty * (kc - k0))
            top = int(np.argmax(score))
            if random is not None:
                rng, alpha = random
                good = np.flatnonzero(score >= (1.0 - alpha) * score[top])
                top = int(good[min(int(rng.uniform() * good.size), good.size - 1)])
            j = int(cand[top])
            kk = int(kc[top])
            earned += gain[top]
            paid[passing[top] > 0] = True
            for axis in range(2):
                lam = mix[top, axis]
                xa, va = x[axis], v[axis]
                for k in range(k0, kk):
                    a = lam * ext[axis][1][0][k] + (1.0 - lam) * ext[axis][0][0][k]
                    out[i, k, axis] = a
                    xa = xa + (dt * va + 0.5 * dt * dt * a)
                    va = va + dt * a
                x[axis], v[axis] = xa, va
            paid[j] = True
            k0 = kk
        for axis in range(2):
            (a_lo, a_hi) = lim[axis][2]
            va = v[axis]
            for k in range(k0, p):
                a = initial[i, 2, axis] if k == 0 else min(max(-va / dt, a_lo), a_hi)
                out[i, k, axis] = a
                va = va + dt * a
    return out, earned
