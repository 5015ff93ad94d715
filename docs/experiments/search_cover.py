"""Session 28: how much of a lost object's belief the looks hold (docs/tracking-history.md, "How
much of the belief a search look holds").

    python search_cover.py SEEDS [--patch FILE] [section.key=value ...]

Simulates ``paired.py``'s loop (20 objects, work-bounded, improved mode; the plans are the real
planner's: this only records) and, at every step of steps 200… at which an object has a particle
cloud (:class:`~camcoord_rs.belief.LostBeliefs`), records before the cloud takes in the step's looks:

- what the executing plan paid for that step: a look at one of the object's search targets (the
  clusters of its cloud), at its predicted mean only, or nothing; and the shares of its targets in
  the planned view;
- the cloud's weight inside the cameras' actual views (the chance of a sighting by the belief);
- the most a single view of either camera could cover at that step, wherever it pointed (boxes
  centred on 200 of the particles' directions, kinematics ignored): what a look placed for the
  belief instead of for a cluster's centre could reach;
- whether the object was seen.

It prints, per kind of look, the steps, the hit rate, the mean covered weight and the mean best
weight; a search look that covers little of what one view could is a placement problem, one that
covers what it could is the belief's spread. ``--patch`` executes a patch first (its settings from
the environment, as in ``paired.py``), e.g. ``cover_search.py``.
"""

import sys

from paired import FIRST, apply_leading_patch, improved_scenario, seeds_of  # first: it picks NumPy's BLAS kernels

import numpy as np  # noqa: E402

N = 20
CANDIDATES = 200
RECORDS = []


def best_box_weight(rig, positions, weights):
    """The largest weight of particles (``positions`` (P, 3), ``weights`` (P,)) one camera's view
    box holds when centred on one of :data:`CANDIDATES` particles' directions (the heaviest first)."""
    from cover_search import views_holding

    pick = np.argsort(-weights, kind="stable")[:CANDIDATES]
    return float((weights @ views_holding(rig, positions, pick, 1.0, backend="numpy")).max())


def install_recorder():
    import camcoord_rs.horizon as H
    from camcoord_rs.geometry import in_view
    from camcoord_rs.tracking import POSITION

    plain_update = H.RecedingHorizon.update

    def update(self, mask, z):
        b = self.beliefs
        if b is not None and self.steps_done >= FIRST and self.current_plan is not None and b.active.any():
            targets = self.last_targets
            looks = self.current_plan.looks[:, :, self._k].any(axis=0)  # (targets,)
            for j in np.flatnonzero(b.active):
                own = targets.objects == j
                search = own.copy()
                search[j] = False
                if looks[search].any():
                    kind = "search"
                elif looks[j]:
                    kind = "searched object's mean" if j in targets.searched else "mean"
                else:
                    kind = "none"
                pts, w = b.states[j][:, POSITION], b.weights[j]
                cams = np.broadcast_to(self.state.angles[:, None, :], (self.rig.m, 1, 2))
                covered = float(w[in_view(self.rig, cams, pts[:, None, :])[:, :, 0].any(axis=0)].sum())
                RECORDS.append(dict(kind=kind, seen=bool(mask[j]),
                                    planned_share=float(targets.share[own & looks].sum()), covered=covered,
                                    best=best_box_weight(self.rig, pts, w)))
        return plain_update(self, mask, z)

    H.RecedingHorizon.update = update


def main(argv):
    seeds, rest = seeds_of(argv[0]), argv[1:]
    rest = apply_leading_patch(rest)
    install_recorder()
    from camcoord_rs.experiment import simulate

    s = improved_scenario(rest)
    for seed in seeds:
        simulate(s, N, seed)
        print(f"seed {seed}: {len(RECORDS)} cloud-steps so far", flush=True)
    kinds = sorted({r["kind"] for r in RECORDS})
    for kind in kinds:
        rows = [r for r in RECORDS if r["kind"] == kind]
        pick = lambda key: np.array([r[key] for r in rows], dtype=float)  # noqa: E731
        print(f"{kind:24s} steps {len(rows):6d}, hit {pick('seen').mean():6.1%}, covered {pick('covered').mean():.3f}, "
              f"best one view {pick('best').mean():.3f}, planned share {pick('planned_share').mean():.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
