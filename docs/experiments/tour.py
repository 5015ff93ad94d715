"""Session 24: a tour across cycles (docs/tracking-history.md, "A tour across cycles"). A patch for
``paired.py``:

    TOUR_BOOST=2 python paired.py run tourA 20 0-47 --patch tour.py
    TOUR_SEARCH=1 TOUR_FLY=1 TOUR_BOOST=2 python paired.py run tourS 20 0-47 --patch tour.py

Before every cycle of the improved mode the cameras' next ``TOUR_T`` (100) steps are scheduled as
one tour. Each object not searched falls due when its forecast λ_max passes ``TOUR_DUE`` (10;
objects already past it are left to the search and sweeps unless ``TOUR_LOST`` is 1). The objects
are taken in the order they fall due, each by the camera that reaches it first, its angles taken
where the camera will meet it; a slew is timed per axis on the rig's rate and acceleration limits
to within ``TOUR_TOL`` (0.5) of the half view, the slower axis deciding, from rest to rest, or with
``TOUR_FLY`` 1 from the camera's current rates through the object at speed (a camera need not stop
to see an object for one step). With ``TOUR_SEARCH`` 1 the tour is then improved by moving one
object at a time to the place, in either camera's sequence, that lowers the summed lateness (steps
past due) most (two passes). An object the tour reaches within the first ``TOUR_WINDOW`` (30: the
plan's horizon) steps, with at most ``TOUR_SLACK`` (inf) steps to spare before it falls due,
weighs ``TOUR_BOOST`` times more in this cycle's plan; the one-cycle search still places every
look and may take any other object on the way. This is what the one-cycle objective cannot see: an
object due after the horizon that only a camera leaving now reaches in time.
"""

import math
import os

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs.geometry import local_angles

BOOST = float(os.environ.get("TOUR_BOOST", "2"))
WINDOW = int(os.environ.get("TOUR_WINDOW", "30"))
SLACK = float(os.environ.get("TOUR_SLACK", "inf"))
DUE = float(os.environ.get("TOUR_DUE", "10"))
STEPS = int(os.environ.get("TOUR_T", "100"))
SEARCH = os.environ.get("TOUR_SEARCH", "0") == "1"  # 1: improve the tour by moving single objects
FLY = os.environ.get("TOUR_FLY", "0") == "1"  # 1: slews pass through objects at speed (final rate free)
TOL = float(os.environ.get("TOUR_TOL", "0.5"))  # a slew ends within this fraction of the half view
LOST = os.environ.get("TOUR_LOST", "0") == "1"  # 1: objects already past TOUR_DUE stay in the tour (due now)
_last = {}
_plain_replan, _plain_plan = H.RecedingHorizon.replan, H.plan


def _axis_time(d, v0, rate, acc, tol, fly):
    """Time (and the rate at arrival) for one axis to come within ``tol`` of a displacement ``d``
    from rate ``v0``: from rest to rest (``fly`` False) or at full speed through it (``fly`` True:
    the final rate is free, as a camera need not stop to see an object for one step)."""
    if abs(d) <= tol:
        return 0.0, (v0 if fly else 0.0)
    sign = 1.0 if d > 0 else -1.0
    d, v0 = abs(d) - tol, max(min(sign * v0, rate), -rate)
    if not fly:
        t = 2 * math.sqrt(d / acc) if d <= rate ** 2 / acc else d / rate + rate / acc
        return t, 0.0
    t0 = 0.0
    if v0 < 0:  # moving away: stop first, then the way back is longer
        t0, d, v0 = -v0 / acc, d + v0 * v0 / (2 * acc), 0.0
    s1 = (rate * rate - v0 * v0) / (2 * acc)
    if s1 >= d:
        v = math.sqrt(v0 * v0 + 2 * acc * d)
        return t0 + (v - v0) / acc, sign * v
    return t0 + (rate - v0) / acc + (d - s1) / rate, sign * rate


def _leg(rig, dt):
    """leg(i, (angles, rates), to) → (steps, (angles, rates) at arrival): camera ``i``'s slew to
    an object at angles ``to``, each axis by :func:`_axis_time`, the slower axis setting the steps.
    Scalar arithmetic throughout (the azimuth wrapped as ``geometry.wrap_angle`` does): the tour's
    search calls it thousands of times a cycle, where NumPy's per-call cost would dominate."""
    specs = []
    for i in range(rig.m):
        rate = [min(-rig.rate_limits[i, a, 0], rig.rate_limits[i, a, 1]) for a in range(2)]
        acc = [min(-rig.accel_limits[i, a, 0], rig.accel_limits[i, a, 1]) for a in range(2)]
        specs.append((rate, acc, [TOL * 0.5 * rig.fov[i, a] for a in range(2)]))

    def leg(i, state, to):
        (frm, rates), (rate, acc, tol) = state, specs[i]
        worst, out = 0.0, []
        for a in range(2):
            d = to[a] - frm[a]
            if a == 1:
                d = (d + math.pi) % (2 * math.pi) - math.pi
            t, v = _axis_time(d, rates[a], rate[a], acc[a], tol[a], FLY)
            worst, out = max(worst, t), out + [v]
        return math.ceil(worst / dt - 1e-9), (to, out)

    return leg


def _arrive(leg, i, t, state, track, steps):
    """Step at which camera ``i``, free at step ``t`` in ``state``, meets an object moving along
    ``track`` (T, 2) (its angles taken where the camera will meet it: two passes), and its state then."""
    k = min(t, steps - 1)
    for _ in range(2):
        k = min(t + leg(i, state, track[k])[0], steps - 1)
    s, after = leg(i, state, track[k])
    arrive = t + s
    return arrive, (track[min(arrive, steps - 1)], after[1])


def _timed(leg, i, seq, start, ang, due, steps):
    """Arrival steps of camera ``i`` along ``seq`` from ``start`` and the lateness they sum to
    (steps past due, plus a thousandth of every arrival: then the earlier the better)."""
    t, state, late, out = 0, start, 0.0, []
    for j in seq:
        arrive, state = _arrive(leg, i, t, state, ang[i][j], steps)
        out.append(arrive)
        late += max(arrive - due[j], 0) + 1e-3 * arrive
        t = arrive + 1
    return out, late


def improve(leg, seqs, start, ang, due, steps, sweeps=2):
    """Or-opt on the cameras' sequences: move one object at a time to the place (in any camera's
    sequence) that lowers the summed lateness most, ``sweeps`` passes over the objects."""
    cost = [_timed(leg, i, s, start[i], ang, due, steps)[1] for i, s in enumerate(seqs)]
    for _ in range(sweeps):
        moved = False
        for x in [j for s in seqs for j in s]:
            src = next(i for i, s in enumerate(seqs) if x in s)
            without = [j for j in seqs[src] if j != x]
            base = _timed(leg, src, without, start[src], ang, due, steps)[1]
            best = (cost[src], None)  # x where it is
            for dst in range(len(seqs)):
                rest = without if dst == src else seqs[dst]
                for pos in range(len(rest) + 1):
                    trial = rest[:pos] + [x] + rest[pos:]
                    c = _timed(leg, dst, trial, start[dst], ang, due, steps)[1]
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
    return [_timed(leg, i, s, start[i], ang, due, steps)[0] for i, s in enumerate(seqs)]


def tour(ctrl):
    """(n,) step at which the tour reaches each object (10⁹: not in the tour), and (n,) the step at
    which it falls due."""
    rig, n = ctrl.rig, ctrl.bank.n
    pos, _, lam = ctrl.bank.forecast(STEPS, return_lambda_max=True)
    if ctrl.truth is not None:
        pos = ctrl.truth(STEPS)
    ang = local_angles(rig, pos, theta0=ctrl.state.angles[:, 1]).tolist()  # (m, n, T, 2)
    over = lam > DUE
    due = np.where(over.any(axis=1), np.argmax(over, axis=1), STEPS)
    todo = np.ones(n, dtype=bool)
    todo[ctrl.last_targets.searched] = False
    if not LOST:  # already past due: the search and sweeps look for them, the tour does not wait on them
        todo &= ~over[:, 0]
    leg = _leg(rig, ctrl.dt)
    start = [(a, r) for a, r in zip(ctrl.state.angles.tolist(), ctrl.state.rates.tolist())]
    free, state, seqs = [0] * rig.m, list(start), [[] for _ in range(rig.m)]
    for j in sorted(np.flatnonzero(todo), key=lambda j: due[j]):  # earliest deadline first
        if min(free) >= STEPS:
            break
        met = [_arrive(leg, i, free[i], state[i], ang[i][j], STEPS) for i in range(rig.m)]
        i = min(range(rig.m), key=lambda i: met[i][0])  # the camera there first
        seqs[i].append(int(j))
        free[i], state[i] = met[i][0] + 1, met[i][1]
    times = (improve(leg, seqs, start, ang, [int(d) for d in due], STEPS) if SEARCH else
             [_timed(leg, i, s, start[i], ang, due, STEPS)[0] for i, s in enumerate(seqs)])
    reach = np.full(n, 10 ** 9)
    for s, t in zip(seqs, times):
        reach[s] = t
    return reach, due


def replan(self):
    _last["ctrl"] = self
    return _plain_replan(self)


def plan(rig, state, objects, weights, dt, **options):
    ctrl = _last["ctrl"]
    if ctrl.mode == "improved":
        reach, due = tour(ctrl)
        boost = (reach < WINDOW) & (due - reach <= SLACK)
        objs = ctrl.last_targets.objects
        weights = np.where(boost[objs][:, None], weights * BOOST, weights)
    return _plain_plan(rig, state, objects, weights, dt, **options)


H.RecedingHorizon.replan, H.plan = replan, plan
