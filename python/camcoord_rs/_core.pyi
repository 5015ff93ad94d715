"""Type stubs of the compiled extension (``rust/src/py/mod.rs``).

Shapes: m cameras, n objects, p steps. Every function raises ``ValueError`` naming the
argument on a wrong shape or a bad scalar; outputs are new arrays owned by NumPy.
"""

import numpy as np
import numpy.typing as npt

__all__ = [
    "local_angles",
    "unwrap_azimuth",
    "build_milp",
    "kalman_predict",
    "kalman_update",
    "kalman_forecast",
    "lambda_max",
    "reachable_angles",
    "greedy_plan",
    "reach_plan",
    "reach_plan_batch",
    "tour_arrivals",
]

_F64 = npt.NDArray[np.float64]

def local_angles(
    camera_positions: _F64, mount: _F64, objects: _F64, theta0: _F64 | None = None
) -> tuple[_F64, npt.NDArray[np.bool_]]:
    """(m, p, 3), (m, 2), (n, p, 3)[, (m,)] -> angles (m, n, p, 2), viewable (m, n, p); with
    ``theta0`` the azimuths are unwrapped against it in the same pass."""

def unwrap_azimuth(angles: _F64, theta0: _F64) -> _F64:
    """(m, n, p, 2), (m,) -> (m, n, p, 2) with the azimuth unwrapped next to ``theta0``."""

def build_milp(
    camera_positions: _F64,
    mount: _F64,
    fov: _F64,
    bounds: _F64,
    initial: _F64,
    objects: _F64,
    weights: _F64,
    dt: float,
    fov_margin: float,
    tighten: bool = False,
    look_margin: _F64 | None = None,
    terminal: _F64 | None = None,
) -> dict:
    """(m, p, 3), (m, 2), (m, 2), (m, 3, 2, 2), (m, 3, 2), (n, p, 3), (n, p); ``look_margin``
    (m, n, p, 2); ``terminal`` (r, 5) rows (camera, axis, cx, cv, b): cx·x + cv·v <= b on the last
    step's angle and rate, after the layout's rows -> dict with
    ``num_col``, ``num_row`` and the HiGHS arrays ``col_cost``, ``col_lower``, ``col_upper``,
    ``integrality`` (int32), ``row_lower``, ``row_upper``, ``a_start``/``a_index`` (int32),
    ``a_value``."""

def kalman_predict(means: _F64, covs: _F64, dt: float, accel_noise_var: float) -> tuple[_F64, _F64]:
    """(n, 9), (n, 9, 9) -> one predicted step (n, 9), (n, 9, 9)."""

def kalman_update(means: _F64, covs: _F64, mask: npt.NDArray[np.bool_], z: _F64, meas_var: float) -> tuple[_F64, _F64]:
    """(n, 9), (n, 9, 9), (n,), (n, 3) -> updated (n, 9), (n, 9, 9)."""

def kalman_forecast(means: _F64, covs: _F64, dt: float, accel_noise_var: float, steps: int) -> tuple[_F64, _F64, _F64]:
    """(n, 9), (n, 9, 9) -> positions (n, steps, 3), covariances (n, steps, 3, 3), λ_max (n, steps)."""

def lambda_max(mats: _F64) -> _F64:
    """(N, 3, 3) symmetric -> (N,) largest eigenvalues."""

def reachable_angles(bounds: _F64, initial: _F64, dt: float, steps: int) -> _F64:
    """(m, 3, 2, 2), (m, 3, 2) -> (m, 2, steps, 2) outer bounds [lo, hi] of reachable angles."""

def greedy_plan(
    angles: _F64,
    allowed: npt.NDArray[np.bool_],
    half: _F64,
    weights: _F64,
    bounds: _F64,
    initial: _F64,
    dt: float,
    wait_penalty: float,
    reverse: bool,
    restarts: int,
    alpha: float,
    seed: int,
    max_seconds: float,
) -> _F64:
    """(m, n, p, 2), (m, n, p), (m, n, p, 2), (n, p), (m, 3, 2, 2), (m, 3, 2), dt, penalty, reverse,
    restarts, alpha, seed, max_seconds (wall-time cap on the restarts) -> accelerations (m, p, 2)
    of the best greedy pass."""

def reach_plan(
    angles: _F64,
    allowed: npt.NDArray[np.bool_],
    half: _F64,
    weights: _F64,
    bounds: _F64,
    initial: _F64,
    dt: float,
    seed: int,
    max_seconds: float,
    max_stale: int,
    max_rounds: int,
    restart_after: int,
    threads: int,
    threshold: float,
    start: npt.NDArray[np.bool_] | None = None,
) -> tuple[_F64, float, int] | None:
    """(m, n, p, 2), (m, n, p), (m, n, p, 2), (n, p), (m, 3, 2, 2), (m, 3, 2), dt, seed,
    max_seconds, max_stale (rounds without a better look set before stopping), max_rounds (rounds
    per search in all; 2**64 - 1 for none), restart_after,
    threads (0: one per core), threshold (share of the best a kept round may lose), start ((m, n, p)
    bool: looks the first search makes first, camera by camera and step by step, where they add
    something and fit; the other searches start afresh) ->
    (accelerations (m, p, 2), value of the looks, rounds), or None when no trajectory stays inside
    the bounds. The look-set search on reachable sets (``reach.rs``)."""

_ReachArrays = tuple[_F64, npt.NDArray[np.bool_], _F64, _F64, _F64, _F64, npt.NDArray[np.bool_] | None]
_ReachScalars = tuple[float, int, float, int, int, int, int, float]

def reach_plan_batch(
    problems: list[tuple[_ReachArrays, _ReachScalars]], workers: int, deadline: float
) -> list[tuple[_F64, float, int] | None]:
    """[((angles, allowed, half, weights, bounds, initial, start or None), (dt, seed, max_seconds,
    max_stale, max_rounds, restart_after, threads, threshold)), ...], workers >= 1, deadline
    (seconds from the call, inf for none) -> what ``reach_plan`` returns for each problem. Every
    search of every problem is one task on a pool of ``workers`` threads, the GIL released once;
    each search's ``max_seconds`` counts from its own start, capped by ``deadline``. With round
    limits and no deadline each answer is ``reach_plan``'s for that problem alone."""

def tour_arrivals(
    angles: _F64,
    due: npt.NDArray[np.int64],
    todo: npt.NDArray[np.bool_],
    start_angles: _F64,
    start_rates: _F64,
    rate: _F64,
    acc: _F64,
    tol: _F64,
    dt: float,
    sweeps: int,
) -> npt.NDArray[np.int64]:
    """(m, n, T, 2), due (n,) int64, todo (n,) bool, camera angles and rates now (m, 2), the largest
    rate and acceleration usable either way and the slews' tolerance (m, 2) each (> 0, > 0, >= 0),
    dt, sweeps (or-opt passes) -> (n,) the step at which a tour of the cameras reaches each object,
    −1 where it does not (``tour.rs``; :func:`camcoord_rs.tour.tour_arrivals`)."""
