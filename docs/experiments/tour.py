"""Session 24: a tour across cycles (docs/tracking-history.md, "A tour across cycles"). A patch for
``paired.py``:

    TOUR_SEARCH=1 TOUR_FLY=1 TOUR_BOOST=2 python paired.py run tourS 20 0-47 --patch tour.py

Before every cycle of the improved mode the cameras' next ``TOUR_T`` (100) steps are scheduled as
one tour. Each object not searched falls due when its forecast λ_max passes ``TOUR_DUE`` (10;
objects already past it are left to the search and sweeps unless ``TOUR_LOST`` is 1). The objects
are taken in the order they fall due, each by the camera that reaches it first, its angles taken
where the camera will meet it; a slew is timed per axis on the rig's rate and acceleration limits
to within ``TOUR_TOL`` (0.5) of the half view, the slower axis deciding, from the camera's current
rates through the object at speed (``TOUR_FLY`` 1: a camera need not stop to see an object for one
step). With ``TOUR_SEARCH`` 1 the tour is then improved by moving one object at a time to the
place, in either camera's sequence, that lowers the summed lateness (steps past due) most (two
passes). An object the tour reaches within the first ``TOUR_WINDOW`` (30: the plan's horizon)
steps, with at most ``TOUR_SLACK`` (inf) steps to spare before it falls due, weighs ``TOUR_BOOST``
times more in this cycle's plan; the one-cycle search still places every look and may take any
other object on the way. This is what the one-cycle objective cannot see: an object due after the
horizon that only a camera leaving now reaches in time.

Since session 39 the package has this tour (``planner.tour_boost``, ``rust/src/tour.rs``), and
this patch times it with the package's kernel (``camcoord_rs.policy.tour_arrivals``): every row
made with ``TOUR_FLY=1`` reruns to the digit (``tourSB37a``'s and ``clairS37a``'s seed 0 checked), and
``TOUR_SEARCH=1 TOUR_FLY=1 TOUR_BOOST=2`` with the other variables unset is the package's
``--set planner.tour_boost=2 --set planner.tour_slack=inf`` (with ``TOUR_SLACK=10``: ``tour_slack`` 10).
The package's tour is on by default since session 39, so a row of this patch reruns with the
package's own tour off, ``--set planner.tour_boost=1`` (without it both would boost). Session 24's
slews from rest to rest (``TOUR_FLY`` 0, rows ``tourA`` and ``tourB``) are not in the package:
rerun them with this file as it was at commit 05e3846.
"""

import os

import numpy as np

import camcoord_rs.horizon as H
import camcoord_rs.policy as P
from camcoord_rs.geometry import local_angles

BOOST = float(os.environ.get("TOUR_BOOST", "2"))
WINDOW = int(os.environ.get("TOUR_WINDOW", "30"))
SLACK = float(os.environ.get("TOUR_SLACK", "inf"))
DUE = float(os.environ.get("TOUR_DUE", "10"))
STEPS = int(os.environ.get("TOUR_T", "100"))
SEARCH = os.environ.get("TOUR_SEARCH", "0") == "1"  # 1: improve the tour by moving single objects
TOL = float(os.environ.get("TOUR_TOL", "0.5"))  # a slew ends within this fraction of the half view
LOST = os.environ.get("TOUR_LOST", "0") == "1"  # 1: objects already past TOUR_DUE stay in the tour (due now)
if os.environ.get("TOUR_FLY", "0") != "1":
    raise SystemExit("tour.py: TOUR_FLY=0 (slews from rest to rest) is not in the package's tour; "
                     "use docs/experiments/tour.py from commit 05e3846")
P.TOUR_TOLERANCE = TOL
_last = {}
_plain_replan, _plain_plan = H.RecedingHorizon.replan, H.plan


def tour(ctrl):
    """(n,) step at which the tour reaches each object (−1: not in the tour), and (n,) the step at
    which it falls due."""
    pos, _, lam = ctrl.bank.forecast(STEPS, return_lambda_max=True)
    if ctrl.truth is not None:
        pos = ctrl.truth(STEPS)
    over = lam > DUE
    due = np.where(over.any(axis=1), np.argmax(over, axis=1), STEPS)
    todo = np.ones(ctrl.bank.n, dtype=bool)
    todo[ctrl.last_targets.searched] = False
    if not LOST:  # already past due: the search and sweeps look for them, the tour does not wait on them
        todo &= ~over[:, 0]
    angles = local_angles(ctrl.rig, pos, theta0=ctrl.state.angles[:, 1])
    reach = P.tour_arrivals(ctrl.rig, ctrl.state, angles, due, todo, ctrl.dt, sweeps=P.TOUR_SWEEPS if SEARCH else 0)
    return reach, due


def replan(self):
    _last["ctrl"] = self
    return _plain_replan(self)


def plan(rig, state, objects, weights, dt, **options):
    ctrl = _last["ctrl"]
    if ctrl.mode == "improved":
        reach, due = tour(ctrl)
        boost = (reach >= 0) & (reach < WINDOW) & (due - reach <= SLACK)
        objs = ctrl.last_targets.objects
        weights = np.where(boost[objs][:, None], weights * BOOST, weights)
    return _plain_plan(rig, state, objects, weights, dt, **options)


H.RecedingHorizon.replan, H.plan = replan, plan
