"""Session 20: keep the looks the previous plan promised (docs/tracking-history.md, "Looks put off, cycle
after cycle"). A patch for ``paired.py``:

    python paired.py run promise 20 0-15 --patch promise.py

Before every cycle of the improved mode, each object the previous plan would first have seen
after its executed steps (at step s of the new plan, counting from now) keeps its weights up to
step s and loses ``PROMISE`` (0.5) of them after: putting a promised look off costs. Objects the
previous plan saw within its executed steps, or not at all, are weighed as shipped.
"""

import os

import numpy as np

import camcoord_rs.horizon as H

PROMISE = float(os.environ.get("PROMISE", "0.5"))
_last = {}
_plain_replan, _plain_plan = H.RecedingHorizon.replan, H.plan


def replan(self):
    # the plan being replaced, its targets and the steps of it executed, before replan moves on
    _last.update(ctrl=self, plan=self.current_plan, targets=self.last_targets, executed=self._k)
    return _plain_replan(self)


def plan(rig, state, objects, weights, dt, **options):
    ctrl, last = _last["ctrl"], _last["plan"]
    if last is not None and ctrl.mode == "improved":
        n, done = ctrl.bank.n, _last["executed"]
        sees = last.sees.any(axis=0)  # (targets, p): some camera sees the target
        first = np.full(n, np.iinfo(np.int64).max)
        for t in np.flatnonzero(sees.any(axis=1)):
            j = _last["targets"].objects[t]
            first[j] = min(first[j], int(np.argmax(sees[t])))
        weights = weights.copy()
        now_targets = ctrl.last_targets.objects  # this cycle's targets (replan sets them first)
        for j in np.flatnonzero((first > done) & (first < np.iinfo(np.int64).max)):
            weights[now_targets == j, first[j] - done + 1:] *= PROMISE
    return _plain_plan(rig, state, objects, weights, dt, **options)


H.RecedingHorizon.replan, H.plan = replan, plan
