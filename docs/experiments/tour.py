"""Session 24: a tour across cycles, earliest deadline first (docs/tracking.md, "A tour across
cycles"). A patch for ``paired.py``:

    TOUR_BOOST=2 python paired.py run tour2 20 0-47 --patch tour.py

Before every cycle of the improved mode the cameras' next ``TOUR_T`` (100) steps are scheduled as
one tour: each object not searched falls due when its forecast λ_max passes ``TOUR_DUE`` (10), and
the objects are taken in the order they fall due, each by the camera that can reach it first (slews
timed on the rig's rate and acceleration limits, to within half the half view, the object's angles
taken at the time of arrival), the camera then free a step later at that object's angles. An object
the tour reaches within the first ``TOUR_WINDOW`` (30: the plan's horizon) steps, and with at most
``TOUR_SLACK`` (inf) steps to spare before it falls due, weighs ``TOUR_BOOST`` times more in this
cycle's plan; the one-cycle search still places every look and may take any other object on the
way. This is what the one-cycle objective cannot see: an object due after the horizon that only
a camera leaving now can reach in time.
"""

import os

import numpy as np

import camcoord_rs.horizon as H
from camcoord_rs.geometry import local_angles, wrap_angle

BOOST = float(os.environ.get("TOUR_BOOST", "2"))
WINDOW = int(os.environ.get("TOUR_WINDOW", "30"))
SLACK = float(os.environ.get("TOUR_SLACK", "inf"))
DUE = float(os.environ.get("TOUR_DUE", "10"))
STEPS = int(os.environ.get("TOUR_T", "100"))
LOST = os.environ.get("TOUR_LOST", "0") == "1"  # 1: objects already past TOUR_DUE stay in the tour (due now)
STATS = {"cycles": 0, "boosted": 0, "late": 0}
_last = {}
_plain_replan, _plain_plan = H.RecedingHorizon.replan, H.plan


def slew_steps(rig, i, frm, to, dt):
    """Steps camera ``i`` needs from rest at angles ``frm`` (..., 2) to rest with ``to`` (..., 2)
    within half its half view (minimum time per axis of a double integrator, the slower axis)."""
    d = np.abs(np.stack([to[..., 0] - frm[..., 0], wrap_angle(to[..., 1] - frm[..., 1])], axis=-1))
    d = np.maximum(d - 0.25 * rig.fov[i], 0.0)
    rate = np.minimum(-rig.rate_limits[i, :, 0], rig.rate_limits[i, :, 1])
    acc = np.minimum(-rig.accel_limits[i, :, 0], rig.accel_limits[i, :, 1])
    t = np.where(d <= rate ** 2 / acc, 2 * np.sqrt(d / acc), d / rate + rate / acc)
    return np.ceil(t.max(axis=-1) / dt).astype(np.int64)


def tour(ctrl):
    """(n,) step at which the tour reaches each object (a large number: not in the tour), and (n,)
    the step at which it falls due."""
    rig, n = ctrl.rig, ctrl.bank.n
    pos, _, lam = ctrl.bank.forecast(STEPS, return_lambda_max=True)
    if ctrl.truth is not None:
        pos = ctrl.truth(STEPS)
    ang = local_angles(rig, pos, theta0=ctrl.state.angles[:, 1])  # (m, n, T, 2)
    over = lam > DUE
    due = np.where(over.any(axis=1), np.argmax(over, axis=1), STEPS)
    reach = np.full(n, 10 ** 9)
    todo = np.ones(n, dtype=bool)
    todo[ctrl.last_targets.searched] = False
    if not LOST:  # already past due: the search and sweeps look for them, the tour does not wait on them
        todo &= ~over[:, 0]
    free = np.zeros(rig.m, dtype=np.int64)
    at = ctrl.state.angles.copy()
    cams = np.arange(rig.m)
    while todo.any() and free.min() < STEPS:
        j = np.flatnonzero(todo)[np.argmin(due[todo])]
        arrive = np.empty(rig.m, dtype=np.int64)
        for i in cams:  # the object's angles where the camera will meet it (two passes)
            k = min(free[i], STEPS - 1)
            for _ in range(2):
                k = min(free[i] + slew_steps(rig, i, at[i], ang[i, j, k], ctrl.dt), STEPS - 1)
            arrive[i] = free[i] + slew_steps(rig, i, at[i], ang[i, j, k], ctrl.dt)
        i = int(np.argmin(arrive))
        reach[j], todo[j] = arrive[i], False
        free[i] = arrive[i] + 1
        at[i] = ang[i, j, min(arrive[i], STEPS - 1)]
    return reach, due


def replan(self):
    _last["ctrl"] = self
    return _plain_replan(self)


def plan(rig, state, objects, weights, dt, **options):
    ctrl = _last["ctrl"]
    if ctrl.mode == "improved":
        reach, due = tour(ctrl)
        boost = (reach < WINDOW) & (due - reach <= SLACK)
        STATS["cycles"] += 1
        STATS["boosted"] += int(boost.sum())
        STATS["late"] += int((reach < 10 ** 9).any() and (due - reach < 0)[reach < 10 ** 9].any())
        objs = ctrl.last_targets.objects
        weights = np.where(boost[objs][:, None], weights * BOOST, weights)
    return _plain_plan(rig, state, objects, weights, dt, **options)


H.RecedingHorizon.replan, H.plan = replan, plan
