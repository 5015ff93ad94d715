"""Session 34: a ``paired.py`` patch that stops paying looks at objects about to land
(docs/tracking-history.md, "Objects about to land (session 34)").

An object back at height 0 is replaced by a new one whose filter starts at its detected spawn
state (SPEC §8), so a tracked object whose λ_max would stay at most ``LAND_TAU`` until it lands,
even if no camera looked at it again, needs no further look: the metric never sees its λ_max pass
10. Such an object's looks weigh ``LAND_FACTOR`` of what they would (not 0: a look on the way
still earns a little). "Lands" is judged on the filter's own forecast over ``LAND_STEPS`` steps,
without looks: the first step at which the forecast puts the object below height 0 with
probability at least ``LAND_ODDS`` (its height's Gaussian), and λ_max up to that step at most
``LAND_TAU``.

    LAND_FACTOR=0.1 python paired.py run land1 20 0-23 --patch landing.py

(A run with one seed, ``camcoord experiment``-like, also counts the objects so judged a cycle:
``LAND_LOG=FILE``.)
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np
    from scipy.special import ndtr

    from camcoord_rs import horizon, policy

    _factor = float(os.environ.get("LAND_FACTOR", "0.1"))
    _tau = float(os.environ.get("LAND_TAU", "8"))
    _odds = float(os.environ.get("LAND_ODDS", "0.9"))
    _steps = int(os.environ.get("LAND_STEPS", "100"))
    _log = os.environ.get("LAND_LOG", "")
    _current = {}

    def landing_unseen(bank):
        """(n,) bool: the objects that land, by the forecast without looks, before their λ_max
        passes ``_tau``."""
        pos, pos_cov, lam = bank.forecast(_steps, return_lambda_max=True)
        sigma = np.sqrt(np.maximum(pos_cov[:, :, 1, 1], 1e-300))
        landed = ndtr(-pos[:, :, 1] / sigma) >= _odds  # (n, steps)
        first = np.where(landed.any(axis=1), landed.argmax(axis=1), _steps)
        worst_by = np.maximum.accumulate(lam, axis=1)  # λ_max up to each step
        lands = first < _steps
        ok = np.zeros(bank.n, dtype=bool)
        ok[lands] = worst_by[lands, first[lands]] <= _tau
        return ok

    _replan = horizon.RecedingHorizon.replan

    def replan(self):
        _current["bank"] = self.bank if self.truth is None else None
        return _replan(self)

    horizon.RecedingHorizon.replan = replan
    _object_weights = policy.object_weights

    def object_weights(rig, positions, lam_ahead, execute, pol, unobserved=None):
        weights = _object_weights(rig, positions, lam_ahead, execute, pol, unobserved)
        bank = _current.get("bank")
        if bank is not None and weights.shape[0] == bank.n:
            safe = landing_unseen(bank)
            weights[safe] *= _factor
            if _log:
                with open(_log, "a") as f:
                    f.write(f"{int(safe.sum())}\n")
        return weights

    policy.object_weights = object_weights
