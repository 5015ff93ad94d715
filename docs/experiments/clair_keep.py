"""Session 38: a ``paired.py`` patch for the clairvoyant planner that keeps some of what the real
planner spends on uncertainty (docs/tracking-history.md,
"How many seeds a row needs; what caution costs the schedule; who is lost (session 38)").

The clairvoyant planner (``planner.clairvoyant = true``) plans on the objects' true future
positions with :func:`camcoord_rs.policy.clairvoyant_policy`: no σ-margins (only 0.05 of the half
view), no sweep points, no search points. Here ``CLAIR_KEEP`` (comma-separated) keeps, on the true
positions, the improved policy's own

- ``margin``: the σ-margins from the filters' covariance (``margin_sigmas``, ``min_margin_fraction``,
  ``max_margin_fraction``), which leave the planner less of each view to place an object in;
- ``sweep``: the azimuth sweep points (``sweep_step``) of objects whose filter's azimuth σ is wide;
- ``search``: the Gaussian search points (``search_spread``) of objects whose filter's angular σ is
  wide (no particle clouds: the planner keeps none on the truth).

Every look then still hits where the truth says, so each row measures what that part of the real
planner's caution costs the schedule alone, without its misses.

    CLAIR_KEEP=margin python paired.py run ck38ma 20 0-47 --set planner.clairvoyant=true --patch clair_keep.py
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    from dataclasses import replace

    import camcoord_rs.horizon as H
    from camcoord_rs import policy as P

    _keep = {k.strip() for k in os.environ.get("CLAIR_KEEP", "").split(",") if k.strip()}
    _unknown = _keep - {"margin", "sweep", "search"}
    if _unknown:
        raise SystemExit(f"CLAIR_KEEP: unknown parts {sorted(_unknown)}; use margin, sweep, search")

    def clairvoyant_policy(policy):
        pol = policy or P.ImprovedPolicy()
        out = P.clairvoyant_policy(pol)
        if "margin" in _keep:
            out = replace(out, margin_sigmas=pol.margin_sigmas, min_margin_fraction=pol.min_margin_fraction,
                          max_margin_fraction=pol.max_margin_fraction)
        if "sweep" in _keep:
            out = replace(out, sweep_step=pol.sweep_step)
        if "search" in _keep:
            out = replace(out, search_spread=pol.search_spread)
        return out

    H.clairvoyant_policy = clairvoyant_policy
