"""Session 34: a ``paired.py`` patch that tells a lost object's particle cloud that the object has
not landed (docs/tracking-history.md, "Objects about to land (session 34)").

An object back at height 0 is replaced by a new one, and the planner learns of it (its filter is
restarted at the detected spawn, SPEC §8). So while an object's filter has not been restarted, the
object is still in the air: a particle of its cloud below height 0 is as impossible as one a
camera had in view while the object was not seen. Here such particles are down-weighted by
``LANDED_WEIGHT`` (default the clouds' ``miss_weight``) at every step, after the package's own
update; a cloud left with no weight starts over from the filter's Gaussian, as one every view has
emptied does.

    python paired.py run nl1a 20 0-11 --patch not_landed.py

``LANDED_LOG=FILE`` appends, a step, the clouds' total weight below ground before the
down-weighting (one line per active cloud).
"""

import os

if __name__ == "patch":  # run by paired.py --patch
    import numpy as np

    from camcoord_rs import belief

    _weight = os.environ.get("LANDED_WEIGHT", "")
    _log = os.environ.get("LANDED_LOG", "")
    _update = belief.LostBeliefs.update

    def update(self, rig, camera_angles, seen, means, covs, lam, restarts):
        _update(self, rig, camera_angles, seen, means, covs, lam, restarts)
        idx = np.flatnonzero(self.active)
        if idx.size == 0:
            return
        below = self.states[idx][:, :, 3] <= 0.0  # state index 3 is the height (POSITION[1])
        if _log:
            with open(_log, "a") as f:
                f.writelines(f"{x:.4f}\n" for x in (self.weights[idx] * below).sum(axis=1))
        if below.any():
            self._down_weight(idx, below, float(_weight) if _weight else self.miss_weight)

    belief.LostBeliefs.update = update
