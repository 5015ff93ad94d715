"""Session 34: how many of a run's visits (runs of consecutive steps an object is seen) were not
needed to keep the object's λ_max at most 10 until it landed (docs/tracking.md, "Objects about to
land (session 34)"): the last visit of a flight, and, in flights that stayed tracked, any one
other visit left out on its own; and, for the loss onsets (λ_max crossing 10), the gap since the
last sighting and the looks the executed plans had at the object in it. The covariances are recomputed from the run's sightings with the
filters' model (they do not depend on the measurements). Flights cut by the run's end are left out.

    camcoord experiment --mode improved --realtime --objects 20 --steps 1000 --seed 1 --work-limit 80 --out DIR
    python final_visits.py DIR/runs/n20_seed1.npz
"""
import sys
import numpy as np
from camcoord_rs.tracking import KalmanBank, POSITION

d = np.load(sys.argv[1])
obs, resp, lam = d["observed"], d["respawned"], d["lambda_max"]
T, n = obs.shape
kb = KalmanBank(np.zeros((1, 9)), np.eye(9)[None], 0.02)
F, Q = kb.transition, kb.process_noise
R = 1e-3 * np.eye(3)
H = np.zeros((3, 9)); H[:, POSITION] = np.eye(3)

def peak(mask, P):
    """max lambda_max of the a-priori position cov over the mask's steps."""
    best = 0.0
    for t in range(len(mask)):
        P = F @ P @ F.T + Q
        best = max(best, np.linalg.eigvalsh(P[np.ix_(POSITION, POSITION)])[-1])
        if mask[t]:
            S = H @ P @ H.T + R
            K = P @ H.T @ np.linalg.inv(S)
            P = (np.eye(9) - K @ H) @ P
    return best

visits = final = unneeded = redundant = 0
for j in range(n):
    starts = [0] + list(np.flatnonzero(resp[:, j]) + 1)
    ends = list(np.flatnonzero(resp[:, j]) + 1) + [T]
    for a, b in zip(starts, ends):
        if b == T:
            continue  # flights cut by the run's start or end
        m = obs[a:b, j].copy()
        # visits = runs of consecutive observed steps
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m.astype(int), [0]])))
        runs = list(zip(edges[::2], edges[1::2]))
        visits += len(runs)
        if not runs:
            continue
        base = peak(m, np.eye(9))
        if base <= 10:
            for s, e in runs[:-1]:
                m3 = m.copy(); m3[s:e] = False
                redundant += peak(m3, np.eye(9)) <= 10
        final += 1
        s, e = runs[-1]
        m2 = m.copy(); m2[s:e] = False
        if peak(m2, np.eye(9)) <= 10 and peak(m, np.eye(9)) <= 10:
            unneeded += 1
print(f"visits in finished flights {visits}; last visits of a flight {final}, not needed {unneeded} "
      f"({unneeded / visits:.1%} of the visits); other visits not needed each on its own, in flights that "
      f"stayed tracked: {redundant}")

# The loss onsets (λ_max crossing 10): the steps since the object was last seen and the looks the
# executed plans had at it in that gap (0 or 1: the plans did not choose it, not a miss).
planned = d["planned"]
onsets = [(j, t, t - (np.flatnonzero(obs[:t, j])[-1] if obs[:t, j].any() else -1))
          for j in range(n) for t in range(1, T) if lam[t, j] > 10 >= lam[t - 1, j]]
looks = [int(planned[t - gap + 1:t + 1, j].sum()) for j, t, gap in onsets]
print(f"loss onsets {len(onsets)}: gaps {sorted(int(g) for _, _, g in onsets)}; planned looks in the gap "
      f"{looks}, 0 or 1 in {sum(x <= 1 for x in looks)}")
