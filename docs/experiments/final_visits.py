"""Session 34: how many of a run's visits (runs of consecutive steps an object is seen) were not
needed to keep the object's λ_max at most 10 until it landed (docs/tracking-history.md, "Objects about to
land (session 34)"): the last visit of a flight, and, in flights that stayed tracked, any one
other visit left out on its own; and, for the loss onsets (λ_max crossing 10), the gap since the
last sighting and the looks the executed plans had at the object in it. The covariances are recomputed from the run's sightings with the
filters' model (they do not depend on the measurements). Flights cut by the run's end are left out.

    camcoord experiment --mode improved --realtime --objects 20 --steps 1000 --seed 1 --work-limit 80 --out DIR
    python final_visits.py DIR/runs/n20_seed1.npz
"""
import sys

import numpy as np

from camcoord_rs.sim.metrics import TRACKED
from camcoord_rs.tracking import KalmanBank, lambda_max

d = np.load(sys.argv[1])
obs, resp, lam = d["observed"], d["respawned"], d["lambda_max"]
T, n = obs.shape


def peak(mask):
    """The largest a-priori λ_max of a flight's filter (the paper scenario's, from the detected
    spawn, P₀ = I) when it is measured at the steps of ``mask``; the covariances do not depend on
    the measurements, so these are zero."""
    bank = KalmanBank(np.zeros((1, 9)), np.eye(9)[None], 0.02)
    best = 0.0
    for seen in mask:
        bank.predict()
        best = max(best, float(lambda_max(bank.position_covs)[0]))
        if seen:
            bank.update(np.ones(1, dtype=bool), np.zeros((1, 3)))
    return best


def without(mask, run):
    """``mask`` with the visit ``run`` (its first and end step) left out."""
    out = mask.copy()
    out[run[0]:run[1]] = False
    return out


visits = final = unneeded = redundant = 0
for j in range(n):
    ends = np.flatnonzero(resp[:, j]) + 1
    for a, b in zip([0, *ends[:-1]], ends):  # the flights that ended by landing, not by the run's end
        m = obs[a:b, j]
        # visits = runs of consecutive observed steps
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m.astype(int), [0]])))
        runs = list(zip(edges[::2], edges[1::2]))
        visits += len(runs)
        if not runs:
            continue
        final += 1
        if peak(m) <= TRACKED:
            redundant += sum(peak(without(m, r)) <= TRACKED for r in runs[:-1])
            unneeded += peak(without(m, runs[-1])) <= TRACKED
print(f"visits in finished flights {visits}; last visits of a flight {final}, not needed {unneeded} "
      f"({unneeded / visits:.1%} of the visits); other visits not needed each on its own, in flights that "
      f"stayed tracked: {redundant}")

# The loss onsets (λ_max crossing 10): the steps since the object was last seen and the looks the
# executed plans had at it in that gap (0 or 1: the plans did not choose it, not a miss).
planned = d["planned"]
lost = lam > TRACKED
onsets = [(j, t, t - (np.flatnonzero(obs[:t, j])[-1] if obs[:t, j].any() else -1))
          for j, t in np.argwhere((lost[1:] & ~lost[:-1]).T) + [0, 1]]  # object by object
looks = [int(planned[t - gap + 1:t + 1, j].sum()) for j, t, gap in onsets]
print(f"loss onsets {len(onsets)}: gaps {sorted(int(g) for _, _, g in onsets)}; planned looks in the gap "
      f"{looks}, 0 or 1 in {sum(x <= 1 for x in looks)}")
