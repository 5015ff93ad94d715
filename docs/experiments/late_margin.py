"""Session 38: a ``paired.py`` patch that scales the σ-margins of the looks after the executed
steps (docs/tracking-history.md,
"How many seeds a row needs; what caution costs the schedule; who is lost (session 38)").

A planned look keeps its object ``margin_sigmas`` (2) angular standard deviations inside the view
at every step of the plan (:func:`camcoord_rs.policy.angular_margin`), so that the look still
finds it if the forecast is off. Looks after the first ``planner.execute`` (5) steps are never
made (the next plan replaces them), yet their margins shrink the views the plan may group objects
in, and with the truth the margins cost the clairvoyant planner 4.6 points of the steps
(``clair_keep.py``). Here the margins at the steps from ``LATE_FROM`` (default 5) on are
multiplied by ``LATE_MARGIN`` (default 0), within ``min_margin_fraction`` and
``max_margin_fraction`` of the half view, as the margins of the executed steps are.
With ``CLAIR_KEEP`` set, ``clair_keep.py`` is applied as well (for the clairvoyant planner).

    LATE_MARGIN=0 python paired.py run lm38a 20 0-49 --patch late_margin.py
    CLAIR_KEEP=margin LATE_MARGIN=0 python paired.py run cklm38 20 0-47 --set planner.clairvoyant=true --patch late_margin.py
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np

    from camcoord_rs import policy as P

    _scale = float(os.environ.get("LATE_MARGIN", "0"))
    _from = int(os.environ.get("LATE_FROM", "5"))
    if os.environ.get("CLAIR_KEEP", ""):
        from paired import apply_patch  # run from this folder, as paired.py is

        apply_patch("clair_keep.py")
    _margin = P.angular_margin

    def angular_margin(rig, positions, lam, sigmas, max_fraction, camera_positions=None, min_fraction=0.0):
        out = _margin(rig, positions, lam, sigmas, max_fraction, camera_positions, min_fraction=min_fraction)
        if out.shape[2] > _from:
            half = 0.5 * rig.fov[:, None, None, :]
            out[:, :, _from:] = np.clip(out[:, :, _from:] * _scale, min_fraction * half, max_fraction * half)
        return out

    P.angular_margin = angular_margin
