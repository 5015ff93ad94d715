"""Session 38: a ``paired.py`` patch that searches an object on its particle cloud as soon as the
cameras have looked where it should be and not found it (docs/tracking-history.md,
"How many seeds a row needs; what caution costs the schedule; who is lost (session 38)").

An unseen object gets a particle cloud once its λ_max passes 1 (``belief.DEFAULT_START``), but it
is searched on the cloud's clusters only once its angular σ passes ``search_threshold`` (0.5) of
the half view; until then the plan looks at its filter's mean, which a look that missed it leaves
where it was (a Kalman filter learns nothing from an empty look). Here an object whose cloud has
had at least ``MISS_MASS`` (default 0.3) of its probability looked at in vain since the cloud began
counts as lost for the search's choice (its σ taken as infinite), so the next plans look for it on
the cloud, which knows where it is not. At most ``max_searched`` (2) objects are searched a cycle,
the most uncertain first, so the objects lost by the σ test still come first.

    MISS_MASS=0.3 python paired.py run ms38a 20 0-23 --patch miss_search.py
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np

    from camcoord_rs import belief, policy

    _mass = float(os.environ.get("MISS_MASS", "0.3"))
    _draw, _down_weight, _sigma = belief.LostBeliefs._draw, belief.LostBeliefs._down_weight, policy._lost_sigma
    _current = []  # the simulation's LostBeliefs (one simulation a process)

    def _kept(self):
        """Per object, the share of its cloud's probability not yet looked at in vain."""
        if not hasattr(self, "kept"):
            self.kept = np.ones(self.n)
            _current[:] = [self]
        return self.kept

    def _draw_patched(self, idx, means, covs):
        _draw(self, idx, means, covs)
        _kept(self)[idx] = 1.0

    def _down_weight_patched(self, idx, impossible, factor):
        # the package's update calls this with the particles some camera had in view while the
        # object was not seen: their weight, before it is cut to ``factor``, was looked at in vain
        share = (self.weights[idx] * impossible).sum(axis=1)
        _kept(self)[idx] *= 1.0 - share * (1.0 - factor)
        _down_weight(self, idx, impossible, factor)

    def lost_sigma(rig, positions, lam, execute, camera_positions=None):
        sigma = _sigma(rig, positions, lam, execute, camera_positions)
        if _current and sigma.shape[0] == _current[0].n:
            b = _current[0]
            sigma = np.where(b.active & (1.0 - b.kept >= _mass), np.inf, sigma)
        return sigma

    belief.LostBeliefs._draw = _draw_patched
    belief.LostBeliefs._down_weight = _down_weight_patched
    policy._lost_sigma = lost_sigma
