"""One constant-acceleration Kalman filter per object (docs/method.md §6): :class:`KalmanBank`,
the observation weights of eq. (41): :func:`paper_weights`, and how often an object must be
seen to stay tracked: :func:`revisit_period`."""

from __future__ import annotations

import functools

import numpy as np

from . import _core
from ._numpy import kalman as _np_kalman
from ._validate import backend_name, check_request, finite_array, positive_int, positive_scalar, step_duration

#: Indices of the positions (x, y, z) in the state (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈).
POSITION = _np_kalman.POSITION


def _covariances(name: str, covs, n: int) -> np.ndarray:
    p = finite_array(name, covs, (n, 9, 9))
    if n and not np.allclose(p, np.swapaxes(p, 1, 2), rtol=1e-9, atol=1e-12):
        raise ValueError(f"{name}: covariance matrices must be symmetric")
    if n and np.any(np.diagonal(p, axis1=1, axis2=2) < 0):
        raise ValueError(f"{name}: covariance matrices must have a non-negative diagonal")
    return np.array(p, dtype=np.float64, copy=True)


class KalmanBank:
    """n independent constant-acceleration Kalman filters, predicted and updated as a batch.

    Parameters
    ----------
    means : (n, 9) array
        State estimates in the order (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈) (length, length/time, length/time²).
    covs : (n, 9, 9) array
        Their covariances (symmetric).
    dt : float
        Step length Δt > 0.
    accel_noise_var : float
        Variance σ² of the random acceleration increment per step and axis (paper: 0.1),
        Q = σ² Σᵢ Kᵢ Kᵢᵀ.
    meas_var : float
        Variance of each position measurement component (paper: 1e-3), R = meas_var · I₃.
    backend : {"rust", "numpy"}

    Attributes
    ----------
    means, covs : arrays as above, the current (a-posteriori or a-priori) estimates.
    restarts : (n,) int array
        How often each filter has been restarted by :meth:`reset` (a new object in its place).
    """

    def __init__(self, means, covs, dt, accel_noise_var=0.1, meas_var=1e-3, backend="rust"):
        self.backend = backend_name(backend)
        self.dt = step_duration(dt)
        self.accel_noise_var = positive_scalar("accel_noise_var", accel_noise_var)
        self.meas_var = positive_scalar("meas_var", meas_var)
        x = finite_array("means", means, (None, 9))
        self.means = np.array(x, dtype=np.float64, copy=True)
        self.covs = _covariances("covs", covs, x.shape[0])
        self.restarts = np.zeros(x.shape[0], dtype=np.int64)

    @property
    def n(self) -> int:
        return self.means.shape[0]

    @property
    def transition(self) -> np.ndarray:
        """(9, 9) transition matrix K of eq. (44)."""
        return _np_kalman.transition(self.dt)

    @property
    def process_noise(self) -> np.ndarray:
        """(9, 9) process noise covariance Q."""
        return _np_kalman.process_noise(self.dt, self.accel_noise_var)

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) current position estimates."""
        return self.means[:, POSITION]

    @property
    def position_covs(self) -> np.ndarray:
        """(n, 3, 3) current position covariances."""
        return self.covs[:, POSITION[:, None], POSITION[None, :]]

    def predict(self) -> None:
        """Advance every filter by one step (a-priori estimates)."""
        if self.backend == "rust":
            self.means, self.covs = _core.kalman_predict(self.means, self.covs, self.dt, self.accel_noise_var)
        else:
            self.means, self.covs = _np_kalman.predict(self.means, self.covs, self.transition, self.process_noise)

    def update(self, mask, z) -> None:
        """Correct the filters with ``mask[j]`` by position measurements ``z[j]``.

        Parameters
        ----------
        mask : (n,) bool array
            Which objects were measured; the others are left unchanged.
        z : (n, 3) array
            Measured positions; rows where ``mask`` is false are ignored (may be anything finite).
        """
        mk = np.asarray(mask)
        if mk.shape != (self.n,) or mk.dtype != np.bool_:
            raise ValueError(f"mask: expected a bool array of shape ({self.n},), got {mk.dtype} {mk.shape}")
        zz = finite_array("z", z, (self.n, 3))
        if self.backend == "rust":
            self.means, self.covs = _core.kalman_update(self.means, self.covs, mk, zz, self.meas_var)
        else:
            self.means, self.covs = _np_kalman.update(self.means, self.covs, mk, zz, self.meas_var)

    def forecast(self, p: int, return_lambda_max: bool = False):
        """Predicted positions and position covariances over p steps; the bank is unchanged.

        Returns
        -------
        pos : (n, p, 3) array
            Step 0 is the current estimate, step k the k-step prediction.
        pos_cov : (n, p, 3, 3) array
        lam : (n, p) array, only with ``return_lambda_max=True``
            Largest eigenvalue of each ``pos_cov``.
        """
        p = positive_int("p", p)
        # outputs of 13 floats per object and step, and as much again of working space
        check_request("forecast", f"{self.n} filters × {p} steps", 2 * 13 * 8 * self.n * p)
        if self.backend == "rust":
            pos, pos_cov, lam = _core.kalman_forecast(self.means, self.covs, self.dt, self.accel_noise_var, p)
        else:
            pos, pos_cov, lam = _np_kalman.forecast(self.means, self.covs, self.transition, self.process_noise, p)
        return (pos, pos_cov, lam) if return_lambda_max else (pos, pos_cov)

    def reset(self, index, means, covs) -> None:
        """Restart the filters ``index`` (e.g. newly detected objects) at ``means``/``covs``."""
        idx = np.atleast_1d(np.asarray(index, dtype=np.intp))
        if np.any((idx < 0) | (idx >= self.n)):
            raise ValueError(f"index: must lie in [0, {self.n}), got {idx.tolist()}")
        self.means[idx] = finite_array("means", means, (idx.size, 9))
        self.covs[idx] = _covariances("covs", covs, idx.size)
        np.add.at(self.restarts, idx, 1)


def lambda_max(mats, backend: str = "rust") -> np.ndarray:
    """Largest eigenvalue of symmetric 3×3 matrices ``mats`` (..., 3, 3) → (...)."""
    backend_name(backend)
    a = finite_array("mats", mats)
    if a.ndim < 2 or a.shape[-2:] != (3, 3):
        raise ValueError(f"mats: expected shape (..., 3, 3), got {a.shape}")
    if backend == "numpy":
        return _np_kalman.lambda_max(a)
    return _core.lambda_max(a.reshape(-1, 3, 3)).reshape(a.shape[:-2])


def paper_weights(pos_cov, backend: str = "rust") -> np.ndarray:
    """Observation weights of eq. (41): ``w[j, k] = (p - k) · λ_max(P_j[p-1])`` (k 0-based).

    Earlier looks pay more; objects whose predicted position is most uncertain at the end of
    the horizon pay most.

    Parameters
    ----------
    pos_cov : (n, p, 3, 3) array
        Predicted position covariances from :meth:`KalmanBank.forecast`.

    Returns
    -------
    (n, p) array, all > 0 for positive-definite covariances.
    """
    pc = finite_array("pos_cov", pos_cov, (None, None, 3, 3))
    n, p = pc.shape[:2]
    if p == 0:
        return np.zeros((n, 0))
    lam = lambda_max(pc[:, -1], backend) if n else np.zeros(0)
    return (p - np.arange(p))[None, :] * lam[:, None]


def _peak_lambda(
    period: int, f: np.ndarray, q: np.ndarray, meas_var: float, threshold: float, max_cycles: int = 10_000
) -> float:
    """Steady-state peak of λ_max of the a-priori position covariance when the object is seen
    once every ``period`` steps; returns early (with a value above ``threshold``) once it is
    certain to exceed it.

    The covariance starts at 0 (perfect knowledge). The Riccati recursion is monotone, so from
    0 the covariance at each phase of the period only grows toward its periodic steady state:
    every peak seen on the way is a lower bound on the steady one."""
    cov = np.zeros((1, 9, 9))
    mean = np.zeros((1, 9))
    seen = np.ones(1, dtype=bool)
    z = np.zeros((1, 3))
    peak = 0.0
    for _ in range(max_cycles):
        for _ in range(period):
            mean, cov = _np_kalman.predict(mean, cov, f, q)
        # the a-priori covariance peaks just before the sighting (it only grows between sightings)
        lam = float(_np_kalman.lambda_max(cov[:, POSITION[:, None], POSITION[None, :]])[0])
        if lam > threshold:
            return lam
        mean, cov = _np_kalman.update(mean, cov, seen, z, meas_var)
        if lam - peak <= 1e-12 * max(lam, 1e-300):
            return lam
        peak = lam
    return peak


def revisit_period(dt, accel_noise_var=0.1, meas_var=1e-3, threshold=None, max_period: int = 100_000) -> int:
    """The longest period (steps) of evenly spaced single sightings that keeps an object tracked.

    With one position measurement every G steps, λ_max of the filter's a-priori position
    covariance (what metric (52) and the tracking threshold look at) settles into a periodic
    pattern whose peak grows with G. This is the largest G whose peak stays at or below
    ``threshold``; so n objects need at least n / G sightings of distinct objects per step,
    whatever the planner. 0 when even a sighting at every step does not keep it (the
    threshold is below the filter's floor).

    Parameters
    ----------
    dt, accel_noise_var, meas_var
        As for :class:`KalmanBank`.
    threshold : float, optional
        Largest λ_max that counts as tracked (length²); default
        :data:`camcoord_rs.sim.metrics.TRACKED`.
    max_period : int
        Search no further than this (returned when even it keeps the object tracked).

    Returns
    -------
    int
    """
    dt = step_duration(dt)
    accel_noise_var = positive_scalar("accel_noise_var", accel_noise_var)
    meas_var = positive_scalar("meas_var", meas_var)
    if threshold is None:
        from .sim.metrics import TRACKED

        threshold = TRACKED
    threshold = positive_scalar("threshold", threshold)
    max_period = positive_int("max_period", max_period)
    return _revisit_period(dt, accel_noise_var, meas_var, threshold, max_period)


@functools.lru_cache(maxsize=64)
def _revisit_period(dt: float, accel_noise_var: float, meas_var: float, threshold: float, max_period: int) -> int:
    """:func:`revisit_period` on validated arguments, cached: every run of a study asks for the
    same filter's period (0.15 s each)."""
    f, q = _np_kalman.transition(dt), _np_kalman.process_noise(dt, accel_noise_var)

    def keeps(period: int) -> bool:
        return _peak_lambda(period, f, q, meas_var, threshold) <= threshold

    if not keeps(1):
        return 0
    # the peak grows with the period: double to bracket the answer, then bisect
    good, bad = 1, 2
    while bad <= max_period and keeps(bad):
        good, bad = bad, 2 * bad
    if bad > max_period:
        if keeps(max_period):
            return max_period
        bad = max_period
    while bad - good > 1:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if keeps(mid) else (good, mid)
    return good
