"""Session 35: a ``paired.py`` patch that gives each tracked object to one camera
(docs/tracking-history.md, "Which camera looks at which object; looks past the threshold (session 35)").

SPEC §4's view is a box in (off-nadir angle φ, azimuth θ): near a camera's nadir or zenith the box
holds a thin wedge, and a small position error turns the azimuth by a lot (session 13's misses at the
poles); nearer the camera's horizon the same box holds more of the sky and the azimuth is better
known. Session 31 found that cameras standing off the spawn, which see the objects away from their
poles, track far more. This patch lets only the camera that sees an object farthest from its poles
(``OWN_RULE=far``; ``near`` the opposite, a control) plan looks at the object's predicted mean,
unless the other camera sees it within ``OWN_BAND`` rad as far from its poles (then both may); the
pole distance is min(φ, π − φ) of the mount-relative off-nadir angle (the cameras of SPEC §8 are
mounted looking straight down), averaged over the horizon. Search and sweep points (the targets after
the first n) stay open to every camera, and a camera still sees whatever its view holds.

    OWN_RULE=far OWN_BAND=0.1 python paired.py run own1a 20 0-23 --patch ownership.py
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np

    from camcoord_rs import horizon, solve

    _rule = os.environ.get("OWN_RULE", "far")
    _band = float(os.environ.get("OWN_BAND", "0.1"))
    if _rule not in ("far", "near"):
        raise SystemExit(f"OWN_RULE: expected far or near, got {_rule!r}")
    _current = {}
    _replan = horizon.RecedingHorizon.replan

    def replan(self):
        _current["n"] = self.bank.n
        return _replan(self)

    horizon.RecedingHorizon.replan = replan
    _look_views = solve._look_views

    def look_views(model, rig, fov_margin, look_margin, backend):
        allowed, half = _look_views(model, rig, fov_margin, look_margin, backend)
        n = min(_current.get("n", 0), allowed.shape[1])
        if n and allowed.shape[0] > 1:
            phi = model.angles[:, :n, :, 0]  # (m, n, p) off-nadir angle
            pole = np.minimum(np.abs(phi), np.abs(np.pi - phi)).mean(axis=2)  # (m, n)
            if _rule == "far":
                keep = pole >= pole.max(axis=0) - _band
            else:
                keep = pole <= pole.min(axis=0) + _band
            allowed = allowed.copy()
            allowed[:, :n, :] &= keep[:, :, None]
        return allowed, half

    solve._look_views = look_views
