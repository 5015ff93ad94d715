"""Session 40: a ``paired.py`` patch that boosts the tour's objects only at the steps that keep
their deadline (docs/tracking-history.md, "The capacity study with the tour; the tour's length,
deadline and boost with the filters; more search a cycle (session 40)").

The package's tour (``planner.tour_boost``, :func:`camcoord_rs.policy.tour_boosted`) multiplies
every target of an object it picks by ``tour_boost`` at every step of the plan. A look after the
object falls due (its forecast λ_max passing ``tour_due``) no longer keeps it tracked, yet it earns
the same boost, so the plan may put the boosted look late and the next plan put it off again
(sessions 21–23: most loss onsets follow plans that only ever put the object's look after
their executed steps). Here the boost holds only at the steps up to ``max(due, arrival) + TW_PAD``
(default 0): up to when the object falls due, or when the tour reaches it if that is later; the
looks after that step keep the object's plain weight times ``TW_LATE`` (default 1).

    TW_PAD=0 python paired.py run tw40a 20 0-23 --set planner.clairvoyant=true --patch tour_window.py
    TW_PAD=0 python paired.py run tw40f 20 0-99 --patch tour_window.py

The patch keeps the package's picking (:func:`camcoord_rs.policy.tour_boosted`, whose call to
``tour_arrivals`` it records); with ``TW_PAD`` 1000 it is the package's tour (``chk40x``
reruns ``ct39s10``'s seed 0 to the digit; the rows were made with an earlier text of this
patch that restated the picking, and ``chk40v`` reruns ``tw40a``'s seed 0 with this one).
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np

    import camcoord_rs.horizon as H
    import camcoord_rs.policy as P

    _pad = int(os.environ.get("TW_PAD", "0"))
    _late = float(os.environ.get("TW_LATE", "1"))
    _tour = {}
    _arrivals = P.tour_arrivals
    _weights = H.RecedingHorizon._tour_weights

    def tour_arrivals(rig, state, angles, due, todo, dt, **options):
        """The package's tour, keeping each object's due step and arrival for the weights below."""
        _tour["due"], _tour["reach"] = due, _arrivals(rig, state, angles, due, todo, dt, **options)
        return _tour["reach"]

    def _tour_weights(self, weights, pol):
        boosted = _weights(self, weights, pol)  # every step of the picked objects' targets boosted
        end = np.maximum(_tour["due"], _tour["reach"]) + _pad  # (n,) the last step whose look keeps it
        late = np.arange(weights.shape[1])[None, :] > end[self.last_targets.objects][:, None]
        return np.where(late & (boosted != weights), weights * _late, boosted)

    P.tour_arrivals = tour_arrivals
    H.RecedingHorizon._tour_weights = _tour_weights
