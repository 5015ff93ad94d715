"""The per-step tracking metrics (49)–(52) of the paper, over the a-priori estimates, how
often a run saw its objects (:func:`visit_statistics`) and how often its planned looks found
them (:func:`look_statistics`)."""

from __future__ import annotations

import numpy as np

from .._numpy.kalman import lambda_max

METRIC_NAMES = ("mean_rel_error", "max_error", "mean_lambda_max", "max_lambda_max")

#: An object is tracked while λ_max of its position covariance is at most this (docs/tracking.md).
TRACKED = 10.0


def tracked_share(lam: np.ndarray) -> float:
    """Share of the objects tracked at one step, from their λ_max(P) (n,): those ≤ :data:`TRACKED`."""
    return float(np.mean(lam <= TRACKED)) if len(lam) else 1.0


def step_metrics(true_pos: np.ndarray, est_pos: np.ndarray, pos_cov: np.ndarray, lam=None) -> dict[str, float]:
    """Metrics of one step.

    Parameters
    ----------
    true_pos, est_pos : (n, 3) arrays
        Actual and a-priori estimated positions.
    pos_cov : (n, 3, 3) array
        A-priori position covariances (docs/method.md §8 **decision**: λ_max of the 3×3 position block,
        the same quantity the weights (41) use).
    lam : (n,) array, optional
        λ_max of ``pos_cov`` when the caller has it already.

    Returns
    -------
    dict
        ``mean_rel_error`` (49) = mean ‖x̂ − x‖ / (1 + ‖x‖); ``max_error`` (50) = max ‖x̂ − x‖;
        ``mean_lambda_max`` (51) and ``max_lambda_max`` (52) over λ_max(P); and
        ``tracked_share``, the share of objects tracked (:func:`tracked_share`), not one of the
        paper's metrics (:data:`METRIC_NAMES`).
    """
    err = np.linalg.norm(est_pos - true_pos, axis=1)
    if lam is None:
        lam = lambda_max(pos_cov)
    else:
        lam = np.asarray(lam, dtype=np.float64)
        if lam.shape != err.shape:
            raise ValueError(f"lam: need one λ_max per object, shape {err.shape}, got {lam.shape}")
    return {
        "mean_rel_error": float(np.mean(err / (1.0 + np.linalg.norm(true_pos, axis=1)))),
        "max_error": float(err.max()),
        "mean_lambda_max": float(lam.mean()),
        "max_lambda_max": float(lam.max()),
        "tracked_share": tracked_share(lam),
    }


def visit_statistics(observed, respawned, execute: int, first: int = 1) -> dict:
    """How often a run saw its objects, over steps ``first``.. (1-based) of its trajectory.

    Parameters
    ----------
    observed, respawned : (steps, n) bool arrays
        Which objects some camera saw at each step, and which landed and were replaced by a new
        object (``RunResult.trajectory``).
    execute : int
        Steps per planning cycle e; cycles start at steps 1, e + 1, 2e + 1, ...

    Returns
    -------
    dict
        ``visits_per_cycle``: distinct objects seen per planning cycle, mean over the cycles
        that lie wholly in the window (None if none does); ``sighting_gap_p90``: 90th percentile,
        over every object, of the steps between consecutive sightings of the same object (not
        across a respawn; None without two such sightings).
    """
    obs = np.asarray(observed, dtype=bool)
    resp = np.asarray(respawned, dtype=bool)
    if obs.ndim != 2 or resp.shape != obs.shape:
        raise ValueError(
            f"observed, respawned: need two (steps, n) arrays of one shape, got {obs.shape} and {resp.shape}"
        )
    execute = int(execute)
    if execute < 1 or not 1 <= first <= max(obs.shape[0], 1):
        raise ValueError(f"execute, first: need execute >= 1 and 1 <= first <= steps, got {execute}, {first}")
    steps, n = obs.shape
    c0, c1 = -(-(first - 1) // execute), steps // execute  # cycles wholly inside the window
    visits = None
    if c1 > c0:
        per_cycle = obs[c0 * execute : c1 * execute].reshape(c1 - c0, execute, n).any(axis=1).sum(axis=1)
        visits = float(per_cycle.mean())
    window, lives = obs[first - 1 :], np.cumsum(resp[first - 1 :], axis=0)  # lives: which object occupies slot j
    j, t = np.nonzero(window.T)  # sightings, object by object, in time order
    same = (j[1:] == j[:-1]) & (lives[t[1:], j[1:]] == lives[t[:-1], j[:-1]])
    gaps = (t[1:] - t[:-1])[same]
    return {"visits_per_cycle": visits, "sighting_gap_p90": float(np.percentile(gaps, 90)) if gaps.size else None}


#: Bins (low, high] of an object's λ_max(P) for :func:`look_statistics` (whichever λ_max the caller
#: bins by), by their lower edges (the first includes 0, the last is open): well known, tracked,
#: lost, lost far beyond.
LOOK_BINS = (0.0, 1.0, TRACKED, 100.0)


def look_statistics(planned, observed, lam, first: int = 1) -> dict:
    """How often the looks a run's plans paid for found their object, over steps ``first``..
    (1-based) of its trajectory.

    Parameters
    ----------
    planned, observed : (steps, n) bool arrays
        Which objects the executing plan paid a look at (at any of its targets) at each step
        (:meth:`RecedingHorizon.planned_looks <camcoord_rs.RecedingHorizon.planned_looks>`), and
        which some camera saw.
    lam : (steps, n) array
        λ_max of each object's position covariance at that step that the looks are binned by
        (:func:`~camcoord_rs.experiment.run_visits` passes the forecast's, what the plan believed
        when it chose the look).

    Returns
    -------
    dict
        ``planned_looks`` (object-steps with a planned look), ``planned_hit_rate`` (share of them
        at which the object was seen; None without any), ``unplanned_sightings`` (object-steps
        seen without a planned look: objects passed over on the way), and
        ``hit_rate_by_uncertainty``: for each λ_max bin of :data:`LOOK_BINS`, ``lambda_max``
        [low, high] (the bin (low, high]; high None for the last), ``planned_looks`` and ``hit_rate``
        (None if empty).
    """
    looks = np.asarray(planned, dtype=bool)
    obs = np.asarray(observed, dtype=bool)
    lam = np.asarray(lam, dtype=np.float64)
    if looks.ndim != 2 or obs.shape != looks.shape or lam.shape != looks.shape:
        raise ValueError(
            f"planned, observed, lam: need three (steps, n) arrays of one shape, got {looks.shape}, "
            f"{obs.shape} and {lam.shape}"
        )
    if not 1 <= first <= max(looks.shape[0], 1):
        raise ValueError(f"first: need 1 <= first <= steps = {looks.shape[0]}, got {first}")
    looks, obs, lam = looks[first - 1 :], obs[first - 1 :], lam[first - 1 :]
    if not np.all(np.isfinite(lam[looks])):
        raise ValueError("lam: must be finite wherever a look is planned (the bin of a look is its λ_max)")
    hits = looks & obs
    # bin of each object-step, bins (low, high] so that λ_max = 10 (tracked) falls below TRACKED
    which = np.maximum(np.searchsorted(LOOK_BINS, lam, side="left") - 1, 0)
    planned_per_bin = np.bincount(which[looks], minlength=len(LOOK_BINS))
    hits_per_bin = np.bincount(which[hits], minlength=len(LOOK_BINS))
    edges = [*LOOK_BINS[1:], None]
    total = int(looks.sum())
    return {
        "planned_looks": total,
        "planned_hit_rate": float(hits.sum() / total) if total else None,
        "unplanned_sightings": int((obs & ~looks).sum()),
        "hit_rate_by_uncertainty": [
            {"lambda_max": [lo, hi], "planned_looks": int(c), "hit_rate": float(h / c) if c else None}
            for lo, hi, c, h in zip(LOOK_BINS, edges, planned_per_bin, hits_per_bin)
        ],
    }
