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
    _update, _draw, _sigma = belief.LostBeliefs.update, belief.LostBeliefs._draw, policy._lost_sigma
    _current = []  # the simulation's LostBeliefs (one simulation a process)

    def _draw_patched(self, idx, means, covs):
        _draw(self, idx, means, covs)
        if not hasattr(self, "kept"):
            self.kept = np.ones(self.n)
        self.kept[idx] = 1.0

    def update(self, rig, camera_angles, seen, means, covs, lam, restarts):
        if not hasattr(self, "kept"):
            self.kept = np.ones(self.n)
            _current[:] = [self]
        # the share of each cloud's weight the cameras have in view now, before the down-weighting
        # (the same test as the package's update, on the clouds that go on)
        go_on = self.active & ~np.asarray(seen, dtype=bool) & (np.asarray(lam) > self.start)
        idx = np.flatnonzero(go_on)
        if idx.size:
            cam = np.asarray(camera_angles, dtype=float)
            pts = self.states[idx][:, :, belief.POSITION].reshape(-1, 1, 3)
            looked = belief.in_view(rig, np.broadcast_to(cam[:, None, :], (rig.m, 1, 2)), pts)[:, :, 0].any(axis=0)
            share = (self.weights[idx] * looked.reshape(idx.size, self.particles)).sum(axis=1)
            self.kept[idx] *= 1.0 - share * (1.0 - self.miss_weight)
        _update(self, rig, camera_angles, seen, means, covs, lam, restarts)

    def lost_sigma(rig, positions, lam, execute, camera_positions=None):
        sigma = _sigma(rig, positions, lam, execute, camera_positions)
        if _current and sigma.shape[0] == _current[0].n:
            b = _current[0]
            sigma = np.where(b.active & (1.0 - b.kept >= _mass), np.inf, sigma)
        return sigma

    belief.LostBeliefs.update = update
    belief.LostBeliefs._draw = _draw_patched
    policy._lost_sigma = lost_sigma
