"""NumPy twin of ``reach.rs``: the look-set search on exact reachable sets, operation for
operation (the same floating-point expressions in the same order, the same generator), so that
with a round limit instead of a deadline both return the same plan. The polygons have a few
dozen vertices and the recursions run along the steps, so the geometry is plain Python over
vertices; what runs over every (camera, object, step) — which looks still fit, what each pays —
is vectorised."""

from __future__ import annotations

import math
import struct
import time

import numpy as np

from .greedy import MASK64, SplitMix64

CLIP_TOL = 1e-12
MERGE_TOL = 1e-13
LOOK_SLACK = 1e-9
CENTRING_MAX = 0.9
CENTRING_ITERATIONS = 8
#: ``max_rounds`` meaning no round limit (reach.rs's usize::MAX)
NO_ROUND_LIMIT = 2**64 - 1
ANGLE, RATE, ACCEL = 0, 1, 2


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _near(a, b):
    return abs(a[0] - b[0]) < MERGE_TOL and abs(a[1] - b[1]) < MERGE_TOL


def hull(pts):
    """Convex hull, counter-clockwise, without collinear points (one or two when degenerate)."""
    pts = sorted(pts)
    out = []
    for q in pts:
        while len(out) >= 2 and _cross(out[-2], out[-1], q) <= 0.0:
            out.pop()
        if not out or not _near(out[-1], q):
            out.append(q)
    if len(out) <= 1:
        return out
    lower = len(out) + 1
    for q in reversed(pts[:-1]):
        while len(out) >= lower and _cross(out[-2], out[-1], q) <= 0.0:
            out.pop()
        out.append(q)
    out.pop()
    if len(out) == 2 and _near(out[0], out[1]):
        out.pop()
    return out


def _merge_close(poly):
    out = []
    for q in poly:
        if not out or not _near(q, out[-1]):
            out.append(q)
    while len(out) > 1 and _near(out[0], out[-1]):
        out.pop()
    return out


def clip(poly, n, c):
    """``poly`` ∩ {q : n·q ≤ c}."""
    if len(poly) == 1:
        return list(poly) if _dot(n, poly[0]) <= c + CLIP_TOL else []
    out = []
    for i, a in enumerate(poly):
        b = poly[(i + 1) % len(poly)]
        da, db = _dot(n, a) - c, _dot(n, b) - c
        ina, inb = da <= CLIP_TOL, db <= CLIP_TOL
        if ina:
            out.append(a)
        if ina != inb:
            t = min(max(da / (da - db), 0.0), 1.0)
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return _merge_close(out)


def clip_box(poly, x, rate=None):
    planes = [((1.0, 0.0), x[1]), ((-1.0, 0.0), -x[0])]
    if rate is not None:
        planes += [((0.0, 1.0), rate[1]), ((0.0, -1.0), -rate[0])]
    for n, c in planes:
        if not math.isfinite(c):
            continue
        if not poly:
            return poly
        poly = clip(poly, n, c)
    return poly


def half_planes(poly):
    if len(poly) == 0:
        return []
    if len(poly) == 1:
        q = poly[0]
        return [(n, _dot(n, q)) for n in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))]
    if len(poly) == 2:
        a, b = poly
        e = (b[0] - a[0], b[1] - a[1])
        length = math.sqrt(_dot(e, e))
        u = (e[0] / length, e[1] / length)
        nrm = (u[1], -u[0])
        return [
            (nrm, _dot(nrm, a)),
            ((-nrm[0], -nrm[1]), -_dot(nrm, a)),
            (u, _dot(u, b)),
            ((-u[0], -u[1]), -_dot(u, a)),
        ]
    out = []
    for i, a in enumerate(poly):
        b = poly[(i + 1) % len(poly)]
        e = (b[0] - a[0], b[1] - a[1])
        length = math.sqrt(_dot(e, e))
        if length < MERGE_TOL:
            continue
        nrm = (e[1] / length, -e[0] / length)
        out.append((nrm, _dot(nrm, a)))
    return out


class AxisModel:
    """One axis of one camera: angle, rate and acceleration limits, the current state."""

    def __init__(self, dt, x, v, a, x0, v0, a0):
        self.dt, self.x, self.v, self.a = float(dt), tuple(x), tuple(v), tuple(a)
        self.x0, self.v0, self.a0 = float(x0), float(v0), float(a0)

    def accel_range(self, k):
        return (self.a0, self.a0) if k == 0 else self.a

    def forward(self, q, a):
        dt = self.dt
        return (q[0] + dt * q[1] + 0.5 * dt * dt * a, q[1] + dt * a)

    def backward(self, q, a):
        dt = self.dt
        v = q[1] - dt * a
        return (q[0] - dt * v - 0.5 * dt * dt * a, v)


def _x_range(poly):
    return (min(q[0] for q in poly), max(q[0] for q in poly))


def _forward_sets(ax: AxisModel, cx, fwd, start):
    """Extends ``fwd`` — the forward sets of ``cx``'s steps before ``start``, kept — to every step
    of ``cx``; False, ``fwd`` holding the sets before the empty one, if some set is empty."""
    del fwd[start:]
    if not fwd:
        first = clip_box([(ax.x0, ax.v0)], cx[0])
        if not first:
            return False
        fwd.append(first)
    for k in range(len(fwd) - 1, len(cx) - 1):
        ar = ax.accel_range(k)
        pts = []
        for q in fwd[k]:
            pts.append(ax.forward(q, ar[0]))
            if ar[1] > ar[0]:
                pts.append(ax.forward(q, ar[1]))
        nxt = clip_box(hull(pts), cx[k + 1], ax.v)
        if not nxt:
            return False
        fwd.append(nxt)
    return True


class ForwardCache:
    """Forward sets kept between feasibility tests that change few constraints (``reach.rs``'s
    ``ForwardSets``): each test recomputes them from the first step whose constraint changed."""

    def __init__(self):
        self.cx, self.fwd = [], []

    def feasible(self, ax: AxisModel, cx):
        """Whether some trajectory meets every constraint ``cx`` on the axis (what
        ``compute_axis`` returns: only its forward pass can fail)."""
        start = min(len(self.fwd), len(cx))
        for k in range(start):
            if not _same_bits(self.cx[k], cx[k]):
                start = k
                break
        self.cx = list(cx)
        return _forward_sets(ax, cx, self.fwd, start)


def _same_bits(a, b):
    return struct.pack("<2d", *a) == struct.pack("<2d", *b)


def compute_axis(ax: AxisModel, cx):
    """(feasible, forward sets, backward sets, windows (p, 2)) for the angle constraints ``cx``."""
    p = len(cx)
    fwd: list = []
    if not _forward_sets(ax, cx, fwd, 0):
        return False, fwd, None, None
    bwd: list = [None] * p
    if p == 1:
        bwd[0] = list(fwd[0])
    else:
        lo, hi = cx[p - 1]
        vlo, vhi = ax.v
        bwd[p - 1] = [(lo, vlo), (hi, vlo), (hi, vhi), (lo, vhi)]
    for k in range(p - 2, -1, -1):
        ar = ax.accel_range(k)
        pts = []
        for q in bwd[k + 1]:
            pts.append(ax.backward(q, ar[0]))
            if ar[1] > ar[0]:
                pts.append(ax.backward(q, ar[1]))
        bwd[k] = clip_box(hull(pts), cx[k], ax.v if k > 0 else None)
    windows = np.empty((p, 2))
    for k in range(p):
        pts = list(fwd[k])
        for n, c in half_planes(bwd[k]):
            if not pts:
                break
            pts = clip(pts, n, c)
        windows[k] = _x_range(pts if pts else fwd[k])
    return True, fwd, bwd, windows


def extract_axis(ax: AxisModel, bwd, centres):
    """Accelerations of the trajectory through ``bwd`` aiming at each look's centre (``centres``
    per step, None where there is no look), braking after the last (``reach.rs``)."""
    p = len(bwd)
    acc = [0.0] * p
    q = (ax.x0, ax.v0)
    d = (0.5 * ax.dt * ax.dt, ax.dt)
    for k in range(p):
        ar = ax.accel_range(k)
        if k + 1 == p:
            acc[k] = ax.a0 if k == 0 else min(max(0.0, ar[0]), ar[1])
            break
        base = ax.forward(q, 0.0)
        lo, hi = ar
        for n, c in half_planes(bwd[k + 1]):
            nb, nd = _dot(n, base), _dot(n, d)
            if abs(nd) < 1e-300:
                continue
            t = (c - nb) / nd
            if nd > 0.0:
                hi = min(hi, t)
            else:
                lo = max(lo, t)
        nxt = next(((kk, centres[kk]) for kk in range(k + 1, p) if centres[kk] is not None), None)
        if nxt is not None:
            t = (nxt[0] - k) * ax.dt
            want = 2.0 * (nxt[1] - q[0] - q[1] * t) / (t * t)
        else:
            want = -q[1] / ax.dt
        a = min(max(want, lo), hi) if lo <= hi else min(max(0.5 * (lo + hi), ar[0]), ar[1])
        acc[k] = a
        q = ax.forward(q, a)
    return acc


def _object_value(sorted_weights):
    """What an object's seen weights (best first) earn under (40): the best of them."""
    return max(sorted_weights[0], 0.0) if sorted_weights else 0.0


class LookSet:
    """The search's state (``reach.rs``'s ``LookSet``)."""

    def __init__(self, angles, allowed, half, weights, bounds, initial, dt):
        self.allowed = allowed
        # each look's interval (``look_interval``), narrowed so its trajectory stays off the edge
        h = np.maximum(half - LOOK_SLACK, 0.5 * half)
        self.lo, self.hi = angles - h, angles + h
        self.weights = weights
        self.m, self.n, self.p = allowed.shape
        self.axes = [
            [
                AxisModel(
                    dt,
                    bounds[i, ANGLE, a],
                    bounds[i, RATE, a],
                    bounds[i, ACCEL, a],
                    initial[i, ANGLE, a],
                    initial[i, RATE, a],
                    initial[i, ACCEL, a],
                )
                for a in range(2)
            ]
            for i in range(self.m)
        ]
        self.looks = [[] for _ in range(self.m)]
        self.sets = [[None, None] for _ in range(self.m)]
        self.windows = np.zeros((self.m, 2, self.p, 2))
        self.count = np.zeros((self.n, self.p), dtype=np.int64)
        self.seen = [[] for _ in range(self.n)]
        self.value = 0.0
        self.ok = all(self.recompute(i) for i in range(self.m))

    def recompute(self, i):
        for axis in range(2):
            ax = self.axes[i][axis]
            cx = [(-math.inf, math.inf)] + [ax.x] * (self.p - 1)
            for j, k in self.looks[i]:
                lo, hi = self.lo[i, j, k, axis], self.hi[i, j, k, axis]
                cx[k] = (max(cx[k][0], float(lo)), min(cx[k][1], float(hi)))
            if any(c[0] > c[1] + CLIP_TOL for c in cx):
                return False
            ok, _, bwd, windows = compute_axis(ax, cx)
            if not ok:
                return False
            self.sets[i][axis] = bwd
            self.windows[i, axis] = windows
        return True

    def gains(self):
        """(n, p) what seeing each object also at each step adds (vectorised ``gain``)."""
        top = np.array([s[0] if s else -np.inf for s in self.seen])  # (n,) each object's best seen weight
        old = np.array([_object_value(s) for s in self.seen])
        w = self.weights
        # only a weight above every seen one raises what the object pays
        return np.where((self.count == 0) & (top[:, None] < w) & (w > 0.0), w - old[:, None], 0.0)

    def fits(self):
        """(m, n, p) whether each camera can add each look (vectorised ``can_add``)."""
        win = np.transpose(self.windows, (0, 2, 1, 3))[:, None]  # (m, 1, p, 2 axes, 2)
        return ((self.lo <= win[..., 1] + CLIP_TOL) & (self.hi >= win[..., 0] - CLIP_TOL)).all(axis=3)

    def mark(self, j, k, add):
        w = float(self.weights[j, k])
        seen = self.seen[j]
        before = _object_value(seen)
        if add:
            self.count[j, k] += 1
            if self.count[j, k] > 1:
                return
            at = sum(1 for x in seen if x >= w)
            seen.insert(at, w)
        else:
            self.count[j, k] -= 1
            if self.count[j, k] > 0:
                return
            if w in seen:
                seen.remove(w)
        self.value += _object_value(seen) - before

    def recreate(self, rng, alpha):
        m, n, p = self.m, self.n, self.p
        banned = np.zeros((m, n, p), dtype=bool)
        while True:
            gain = self.gains()
            ok = self.allowed & ~banned & self.fits() & (gain > 1e-12)[None]
            if not ok.any():
                return
            best = gain[ok.any(axis=0)].max()
            ok &= (gain >= (1.0 - alpha) * best)[None]
            j, k, i = np.nonzero(np.transpose(ok, (1, 2, 0)))  # the kernel's (object, step, camera) order
            if len(j) == 1 or alpha <= 0.0:
                pick = int(np.argmax(gain[j, k]))
            else:
                pick = rng.next_u64() % len(j)
            i, j, k = int(i[pick]), int(j[pick]), int(k[pick])
            if not self.try_add(i, j, k):
                banned[i, j, k] = True

    def try_add(self, i, j, k):
        """Adds and marks camera i's look at (j, k); False, nothing changed, when the sets refuse
        it although the window test passed (``reach.rs``'s ``try_add``)."""
        kept = list(self.sets[i]), self.windows[i].copy()
        self.looks[i].append((j, k))
        if self.recompute(i):
            self.mark(j, k, True)
            return True
        self.looks[i].pop()
        self.sets[i], self.windows[i] = kept  # the sets of the looks before, as reach.rs restores them
        return False

    def add_looks(self, start):
        """The looks of ``start`` ((i, j, k) in order) that add something and still fit
        (``reach.rs``'s ``add_looks``)."""
        for i, j, k in start:
            if not (i < self.m and j < self.n and k < self.p and self.allowed[i, j, k]):
                continue
            if self.gains()[j, k] > 1e-12 and self.fits()[i, j, k]:
                self.try_add(i, j, k)

    def ruin(self, drop):
        for i in range(self.m):
            kept, removed = [], []
            for j, k in self.looks[i]:
                (removed if drop(i, j, k) else kept).append((j, k))
            self.looks[i] = kept
            for j, k in removed:
                self.mark(j, k, False)
            if removed:
                self.recompute(i)

    def restore(self, looks):
        self.ruin(lambda i, j, k: True)
        for i, lk in enumerate(looks):
            self.looks[i] = list(lk)
            for j, k in lk:
                self.mark(j, k, True)
            self.recompute(i)

    def look_intervals(self, i, axis):
        iv = [None] * self.p
        for j, k in self.looks[i]:
            lo, hi = float(self.lo[i, j, k, axis]), float(self.hi[i, j, k, axis])
            iv[k] = (lo, hi) if iv[k] is None else (max(iv[k][0], lo), min(iv[k][1], hi))
        return iv

    def _shrunk_constraints(self, i, axis, iv, share):
        x = self.axes[i][axis].x
        cx = []
        for k in range(self.p):
            base = (-math.inf, math.inf) if k == 0 else x
            if iv[k] is None:
                cx.append(base)
            else:
                a, b = iv[k]
                mid, h = 0.5 * (a + b), (1.0 - share[k]) * (0.5 * (b - a))
                cx.append((max(base[0], mid - h), min(base[1], mid + h)))
        return cx

    def _largest_share(self, i, axis, iv, lows, at, work):
        """(share, whether any share tried fit) of ``reach.rs``'s ``largest_share``, feasibility
        tested on the forward sets in ``work`` (a ``ForwardCache``)."""
        lo, hi = (0.0 if at is None else lows[at]), CENTRING_MAX
        fit = False
        for _ in range(CENTRING_ITERATIONS):
            mid = 0.5 * (lo + hi)
            share = [mid] * self.p if at is None else lows[:at] + [mid] + lows[at + 1 :]
            cx = self._shrunk_constraints(i, axis, iv, share)
            if all(c[0] <= c[1] + CLIP_TOL for c in cx) and work.feasible(self.axes[i][axis], cx):
                lo, fit = mid, True
            else:
                hi = mid
        return lo, fit

    def centred_sets(self, i, axis):
        """(backward sets, middles) with the looks shrunk toward their middles (``centred_sets``):
        the bisections on forward sets alone, the sets of the shares found computed once."""
        iv = self.look_intervals(i, axis)
        centres = [None if c is None else 0.5 * (c[0] + c[1]) for c in iv]
        work = ForwardCache()
        lo, fit = self._largest_share(i, axis, iv, [0.0] * self.p, None, work)
        lows = [lo] * self.p
        for k in range(self.p):
            if iv[k] is not None:
                lows[k], fits = self._largest_share(i, axis, iv, lows, k, work)
                fit |= fits
        if not fit:  # no share fits (rounding only): the search's own sets
            return self.sets[i][axis], centres
        ok, _, bwd, _ = compute_axis(self.axes[i][axis], self._shrunk_constraints(i, axis, iv, lows))
        assert ok, "the shares found fit"
        return bwd, centres

    def accels(self):
        out = np.zeros((self.m, self.p, 2))
        for i in range(self.m):
            for axis in range(2):
                bwd, centres = self.centred_sets(i, axis)
                out[i, :, axis] = extract_axis(self.axes[i][axis], bwd, centres)
        return out


def _search(args, seed, max_seconds, max_stale, max_rounds, restart_after, threshold, started, start=()):
    ls = LookSet(*args)
    if not ls.ok:
        return None
    m, n, p = ls.m, ls.n, ls.p
    rng = SplitMix64(seed)
    ls.add_looks(start)
    ls.recreate(rng, 0.0)
    # as reach.rs: leave time for the trajectory through the best sets (about two insertions)
    # and start a round only if the longest so far still ends in time
    finish = 2.0 * (time.perf_counter() - started)
    longest_round = 0.0
    best = (ls.value, [list(lk) for lk in ls.looks])
    current = best
    rounds = stale = 0
    chain_best, chain_stale = best[0], 0
    while True:
        if chain_stale >= restart_after:
            ls.ruin(lambda i, j, k: True)
            ls.recreate(rng, 0.3 * rng.uniform())
            current = (ls.value, [list(lk) for lk in ls.looks])
            chain_best, chain_stale = ls.value, 0
        elapsed = time.perf_counter() - started
        if (
            elapsed + longest_round + finish >= max_seconds
            or stale >= max_stale
            or rounds >= max_rounds
            or n == 0
            or p < 2
        ):
            break
        rounds += 1
        stale += 1
        chain_stale += 1
        kind = rng.next_u64() % 3
        if kind == 0:
            cam = rng.next_u64() % m
            length = 3 + rng.next_u64() % max(p // 2, 1)
            k1 = rng.next_u64() % p
            ls.ruin(lambda i, j, k: i == cam and k1 <= k < k1 + length)
        elif kind == 1:
            count = 1 + rng.next_u64() % 3
            picks = [rng.next_u64() % n for _ in range(count)]
            ls.ruin(lambda i, j, k: j in picks)
        else:
            ls.ruin(lambda i, j, k: rng.next_u64() % 4 == 0)
        ls.recreate(rng, 0.3 * rng.uniform())
        longest_round = max(longest_round, time.perf_counter() - started - elapsed)
        # the share falls over the time limit, or else over the round limit (as reach.rs)
        if math.isfinite(max_seconds) and max_seconds > 0:
            share = threshold * max(1.0 - elapsed / max_seconds, 0.0)
        elif max_rounds < NO_ROUND_LIMIT:
            share = threshold * max(1.0 - rounds / max_rounds, 0.0)
        else:
            share = 0.0
        if ls.value >= current[0] - share * best[0] - 1e-9:
            current = (ls.value, [list(lk) for lk in ls.looks])
            if ls.value > chain_best + 1e-9:
                chain_best, chain_stale = ls.value, 0
            if ls.value > best[0] + 1e-9:
                best = current
                stale = 0
        else:
            ls.restore(current[1])
    return best[0], best[1], rounds


def start_looks(start):
    """(i, j, k) of the looks of ``start`` ((m, n, p) bool, or None), camera by camera, step by
    step: the order ``_core.reach_plan`` makes them in."""
    if start is None:
        return []
    i, k, j = np.nonzero(np.transpose(np.asarray(start, dtype=bool), (0, 2, 1)))
    return [(int(a), int(b), int(c)) for a, b, c in zip(i, j, k)]


def reach_best(
    angles,
    allowed,
    half,
    weights,
    bounds,
    initial,
    dt,
    seed,
    max_seconds,
    max_stale,
    max_rounds,
    restart_after,
    threads,
    threshold,
    start=None,
):
    """(accelerations (m, p, 2), value of the looks, rounds) as ``_core.reach_plan``, or None.
    The ``threads`` searches run one after the other (on a shared deadline); the first begins
    with the looks of ``start`` ((m, n, p) bool) that fit."""
    started = time.perf_counter()
    args = (
        np.asarray(angles, dtype=np.float64),
        np.asarray(allowed, dtype=bool),
        np.asarray(half, dtype=np.float64),
        np.asarray(weights, dtype=np.float64),
        np.asarray(bounds, dtype=np.float64),
        np.asarray(initial, dtype=np.float64),
        float(dt),
    )
    threads = max(int(threads), 1)
    if start is not None and np.shape(start) != np.shape(allowed):
        raise ValueError(f"start: expected shape {np.shape(allowed)}, got {np.shape(start)}")
    first = start_looks(start)
    runs = [
        _search(
            args,
            (int(seed) + 0x5851F42D4C957F2D * t) & MASK64,
            max_seconds,
            max_stale,
            max_rounds,
            restart_after,
            threshold,
            started,
            first if t == 0 else (),
        )
        for t in range(threads)
    ]
    runs = [r for r in runs if r is not None]
    if not runs:
        return None
    best = None
    for value, looks, _ in runs:
        if best is None or value > best[0] + 1e-9:
            best = (value, looks)
    ls = LookSet(*args)
    ls.restore(best[1])
    return ls.accels(), best[0], sum(r[2] for r in runs)
