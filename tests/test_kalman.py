"""The Kalman bank against filterpy's KalmanFilter, step by step, and its own contract."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

import camcoord_rs as cc

DT, Q_VAR, R_VAR = 0.02, 0.1, 1e-3


def filterpy_filter(x0, p0):
    kf = KalmanFilter(dim_x=9, dim_z=3)
    f1 = np.array([[1, DT, DT * DT / 2], [0, 1, DT], [0, 0, 1]])
    kf.F = np.kron(np.eye(3), f1)
    kf.H = np.zeros((3, 9))
    kf.H[0, 0] = kf.H[1, 3] = kf.H[2, 6] = 1.0
    g = np.zeros((9, 3))
    for a in range(3):  # K_1, K_2, K_3 of eqs. (45)-(47)
        g[3 * a : 3 * a + 3, a] = [DT * DT / 2, DT, 1.0]
    kf.Q = Q_VAR * g @ g.T
    kf.R = R_VAR * np.eye(3)
    kf.x = x0.copy()
    kf.P = p0.copy()
    return kf


@pytest.mark.parametrize("backend", ["rust", "numpy"])
def test_bank_matches_filterpy_step_by_step(backend):
    rng = np.random.default_rng(7)
    n = 6
    means = rng.normal(0, 5, (n, 9))
    a = rng.normal(0, 1, (n, 9, 9))
    covs = a @ np.swapaxes(a, 1, 2) + 0.5 * np.eye(9)
    bank = cc.KalmanBank(means, covs, DT, Q_VAR, R_VAR, backend=backend)
    filters = [filterpy_filter(means[j], covs[j]) for j in range(n)]
    for _ in range(40):
        bank.predict()
        for kf in filters:
            kf.predict()
        mask = rng.random(n) < 0.6
        z = rng.normal(0, 5, (n, 3))
        bank.update(mask, z)
        for j, kf in enumerate(filters):
            if mask[j]:
                kf.update(z[j])
        want_x = np.array([kf.x for kf in filters])
        want_p = np.array([kf.P for kf in filters])
        np.testing.assert_allclose(bank.means, want_x, rtol=1e-10, atol=1e-10 * np.abs(want_x).max())
        np.testing.assert_allclose(bank.covs, want_p, rtol=1e-10, atol=1e-10 * np.abs(want_p).max())


def test_forecast_matches_repeated_filterpy_predictions_and_leaves_the_bank_unchanged():
    rng = np.random.default_rng(3)
    means = rng.normal(0, 5, (3, 9))
    covs = np.tile(np.eye(9), (3, 1, 1))
    bank = cc.KalmanBank(means, covs, DT, Q_VAR, R_VAR)
    pos, pos_cov, lam = bank.forecast(12, return_lambda_max=True)
    np.testing.assert_array_equal(bank.means, means)
    for j in range(3):
        kf = filterpy_filter(means[j], covs[j])
        for k in range(12):
            if k:
                kf.predict()
            np.testing.assert_allclose(pos[j, k], kf.x[[0, 3, 6]], rtol=1e-12, atol=1e-12)
            block = kf.P[np.ix_([0, 3, 6], [0, 3, 6])]
            np.testing.assert_allclose(pos_cov[j, k], block, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(lam[j, k], np.linalg.eigvalsh(block)[-1], rtol=1e-12)


def test_unmasked_filters_are_untouched_by_update():
    bank = cc.KalmanBank(np.zeros((2, 9)), np.tile(np.eye(9), (2, 1, 1)), DT)
    before = bank.covs.copy()
    bank.update(np.array([False, True]), np.array([[5.0, 5, 5], [1, 2, 3]]))
    np.testing.assert_array_equal(bank.covs[0], before[0])
    assert bank.covs[1, 0, 0] < 0.01


def test_paper_weights_follow_eq_41():
    pc = np.zeros((2, 4, 3, 3))
    pc[0, -1] = np.diag([1.0, 3.0, 2.0])
    pc[1, -1] = np.diag([0.5, 0.5, 0.5])
    pc[:, :-1] = np.eye(3)
    w = cc.paper_weights(pc)
    np.testing.assert_allclose(w, [[12.0, 9.0, 6.0, 3.0], [2.0, 1.5, 1.0, 0.5]])


def _filterpy_peak(period: int, steps: int = 4000) -> float:
    """Peak a-priori λ_max of a filterpy filter seen once every ``period`` steps, over the last
    two periods of a long run from P0 = I (an independent check of revisit_period)."""
    kf = filterpy_filter(np.zeros(9), np.eye(9))
    peaks = []
    for t in range(1, steps + 1):
        kf.predict()
        if t > steps - 2 * period:
            peaks.append(np.linalg.eigvalsh(kf.P[np.ix_([0, 3, 6], [0, 3, 6])])[-1])
        if t % period == 0:
            kf.update(np.zeros(3))
    return max(peaks)


def test_revisit_period_is_the_longest_period_filterpy_keeps_tracked():
    period = cc.revisit_period(DT, Q_VAR, R_VAR, threshold=10.0)
    assert period == 67  # the paper scenario's filter (docs/tracking.md, "How it is measured")
    assert _filterpy_peak(period) <= 10.0 < _filterpy_peak(period + 1)
    # the default threshold is the tracking threshold of the capacity study
    assert cc.revisit_period(DT, Q_VAR, R_VAR) == period


def test_revisit_period_shrinks_with_noise_and_grows_with_the_threshold():
    base = cc.revisit_period(DT, Q_VAR, R_VAR, threshold=10.0)
    assert cc.revisit_period(DT, 10 * Q_VAR, R_VAR, threshold=10.0) < base
    assert cc.revisit_period(DT, Q_VAR, R_VAR, threshold=100.0) > base
    # below the filter's floor (seen every step) nothing keeps it; the search stops at max_period
    assert cc.revisit_period(DT, Q_VAR, R_VAR, threshold=1e-6) == 0
    assert cc.revisit_period(DT, Q_VAR, R_VAR, threshold=1e9, max_period=50) == 50
    for kwargs, needle in [
        (dict(dt=0.0), "dt"),
        (dict(accel_noise_var=-1.0), "accel_noise_var"),
        (dict(meas_var=np.nan), "meas_var"),
        (dict(threshold=0.0), "threshold"),
        (dict(max_period=0), "max_period"),
    ]:
        with pytest.raises(ValueError, match=needle):
            cc.revisit_period(**{**dict(dt=DT, accel_noise_var=Q_VAR, meas_var=R_VAR), **kwargs})
