"""Session 35: a ``paired.py`` patch that pays less (or more) for a look made after its object's
forecast λ_max has passed the tracking threshold (docs/tracking-history.md, "Which camera looks at which object;
looks past the threshold (session 35)").

The weights grow with the forecast λ_max at the look's step, so of two looks at an object about to be
lost the later one weighs about as much as the earlier (weight_decay takes a little off), while the
metric counts every step the object spends past 10 before the look. Loss episodes cut at one step
would leave some object lost at 1.5–2 % of the steps instead of 25–38 % (`loss_episodes.py`, seeds 0–7):
most of them are short. Here, for an object still tracked now (forecast λ_max at the first step at
most ``CROSS_TAU``, 10) whose forecast passes ``CROSS_TAU`` within the horizon, a look at a step past
that weighs ``CROSS_FACTOR`` of what it would (below 1 less: looks before the crossing preferred; above
1 more: such objects preferred); the looks before, and every look at an object already past it (the
searched ones), are unchanged.

    CROSS_FACTOR=0.7 python paired.py run cr7a 20 0-11 --patch crossing.py
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    from camcoord_rs import policy

    _factor = float(os.environ.get("CROSS_FACTOR", "0.7"))
    _tau = float(os.environ.get("CROSS_TAU", "10"))
    _object_weights = policy.object_weights

    def object_weights(rig, positions, lam_ahead, execute, pol, unobserved=None):
        weights = _object_weights(rig, positions, lam_ahead, execute, pol, unobserved)
        past = lam_ahead > _tau  # (n, p), the filter's forecast (before the near factor)
        past[lam_ahead[:, 0] > _tau] = False  # already lost: searched, unchanged
        weights[past] *= _factor
        return weights

    policy.object_weights = object_weights
