"""Rust kernels and their NumPy twins agree: identical CSC structure, values to 1e-12."""

import numpy as np
import pytest

import camcoord_rs as cc
from scenarios import objects_near, paper_rig, weights_for

RTOL = 1e-12

# (m, n, p) including the odd ones: one camera, one object, two steps, no objects.
SHAPES = [(1, 1, 2), (2, 5, 30), (3, 4, 7), (1, 0, 5), (4, 3, 2), (2, 1, 1)]


def close(a, b, rtol=RTOL):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype
    finite = np.isfinite(a)
    assert np.array_equal(finite, np.isfinite(b))
    assert np.array_equal(a[~finite], b[~finite])
    scale = np.abs(a[finite]).max(initial=1.0)
    np.testing.assert_allclose(a[finite], b[finite], rtol=rtol, atol=rtol * scale)


def random_state(rig, seed):
    rng = np.random.default_rng(seed)
    m = rig.m
    return cc.CameraState(rng.uniform(-3, 3, (m, 2)), rng.uniform(-2, 2, (m, 2)), rng.uniform(-50, 50, (m, 2)))


@pytest.mark.parametrize("m,n,p", SHAPES)
def test_local_angles_agree(m, n, p):
    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=n + p)
    close(cc.local_angles(rig, obj, backend="rust"), cc.local_angles(rig, obj, backend="numpy"))


def test_local_angles_agree_on_non_contiguous_inputs():
    rig = paper_rig(3)
    big = objects_near(rig, 8, 40, seed=3)
    obj = big[::2, ::3]  # strided view
    assert not obj.flags.c_contiguous
    cams = np.random.default_rng(1).normal(0, 10, (3, 40, 3))[:, ::3]
    r = cc.local_angles(rig, obj, backend="rust", camera_positions=cams)
    close(r, cc.local_angles(rig, obj, backend="numpy", camera_positions=cams))
    close(
        r, cc.local_angles(rig, np.ascontiguousarray(obj), backend="rust", camera_positions=np.ascontiguousarray(cams))
    )


def test_fortran_ordered_inputs_are_read_in_c_order():
    # A Fortran-ordered array is contiguous, but not in C order: the bindings once read its
    # memory as if it were (found with world.positions[:, None], a column slice of the states).
    rig = paper_rig(2)
    obj = objects_near(rig, 5, 7, seed=2)
    f_obj = np.asfortranarray(obj)
    assert f_obj.flags.f_contiguous and not f_obj.flags.c_contiguous
    close(cc.local_angles(rig, f_obj, backend="rust"), cc.local_angles(rig, obj, backend="numpy"))
    w = weights_for(5, 7)
    state = random_state(rig, 1)
    r = cc.build_milp(rig, state, f_obj, np.asfortranarray(w), 0.02, backend="rust")
    q = cc.build_milp(rig, state, obj, w, 0.02, backend="numpy")
    np.testing.assert_array_equal(r.a_index, q.a_index)
    close(r.a_value, q.a_value)
    close(r.row_upper, q.row_upper)
    means, covs = random_bank_arrays(6, seed=2)
    bank_r = cc.KalmanBank(np.asfortranarray(means), np.asfortranarray(covs), 0.05, backend="rust")
    bank_q = cc.KalmanBank(means, covs, 0.05, backend="numpy")
    for a, b in zip(bank_r.forecast(3, True), bank_q.forecast(3, True)):
        close(a, b)
    pc = np.asfortranarray(covs[:, :3, :3].reshape(6, 1, 3, 3).repeat(4, axis=1))
    close(cc.lambda_max(pc, backend="rust"), cc.lambda_max(np.ascontiguousarray(pc), backend="numpy"))


def test_object_at_the_camera_gives_finite_angles_in_both_backends():
    rig = paper_rig(2)
    obj = objects_near(rig, 2, 4)
    obj[1, 2] = rig.positions[0]
    for backend in ("rust", "numpy"):
        a = cc.local_angles(rig, obj, backend=backend)
        assert np.all(np.isfinite(a))
    close(cc.local_angles(rig, obj, backend="rust"), cc.local_angles(rig, obj, backend="numpy"))


@pytest.mark.parametrize("m,n,p", SHAPES)
def test_unwrap_agrees(m, n, p):
    rng = np.random.default_rng(m * 100 + n * 10 + p)
    ang = rng.uniform(-np.pi, np.pi, (m, n, p, 2))
    t0 = rng.uniform(-15, 15, m)
    close(cc.unwrap_azimuth(ang, t0, backend="rust"), cc.unwrap_azimuth(ang, t0, backend="numpy"))


@pytest.mark.parametrize("tighten", [True, False])
@pytest.mark.parametrize("m,n,p", SHAPES)
def test_milp_agrees(m, n, p, tighten):
    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=n + p)
    w = weights_for(n, p, seed=p)
    state = random_state(rig, seed=m + n)
    r = cc.build_milp(rig, state, obj, w, 0.02, backend="rust", tighten=tighten)
    q = cc.build_milp(rig, state, obj, w, 0.02, backend="numpy", tighten=tighten)
    assert (r.num_col, r.num_row) == (q.num_col, q.num_row)
    assert (r.num_col, r.num_row) == (r.layout.num_col, r.layout.num_row + r.braking_rows)
    assert (r.braking_rows > 0) == (tighten and p > 1)  # the braking set's rows, compared too
    assert r.layout == q.layout
    # the structure is identical bit for bit
    for name in ("a_start", "a_index", "integrality"):
        assert getattr(r, name).dtype == np.int32
        np.testing.assert_array_equal(getattr(r, name), getattr(q, name))
    for name in ("a_value", "col_cost", "col_lower", "col_upper", "row_lower", "row_upper"):
        close(getattr(r, name), getattr(q, name))


def test_milp_agrees_on_non_contiguous_inputs_and_moving_cameras():
    rig = paper_rig(2)
    obj = objects_near(rig, 6, 20, seed=5)[::2, ::2]
    w = weights_for(6, 20)[::2, ::2]
    cams = (rig.positions[:, None, :] + np.linspace(0, 5, 20)[None, :, None])[:, ::2]
    state = random_state(rig, 4)
    r = cc.build_milp(rig, state, obj, w, 0.02, backend="rust", camera_positions=cams)
    q = cc.build_milp(rig, state, obj, w, 0.02, backend="numpy", camera_positions=cams)
    np.testing.assert_array_equal(r.a_index, q.a_index)
    close(r.a_value, q.a_value)
    close(r.row_upper, q.row_upper)


def random_bank_arrays(n, seed):
    rng = np.random.default_rng(seed)
    means = rng.normal(0, 10, (n, 9))
    a = rng.normal(0, 1, (n, 9, 9))
    covs = a @ np.swapaxes(a, 1, 2) + np.eye(9)
    return means, covs


@pytest.mark.parametrize("n", [0, 1, 7])
def test_kalman_bank_agrees(n):
    means, covs = random_bank_arrays(n, seed=n)
    banks = {b: cc.KalmanBank(means, covs, 0.02, 0.1, 1e-3, backend=b) for b in ("rust", "numpy")}
    rng = np.random.default_rng(42)
    for _ in range(25):
        mask = rng.random(n) < 0.5
        z = rng.normal(0, 10, (n, 3))
        for bank in banks.values():
            bank.predict()
            bank.update(mask, z)
        close(banks["rust"].means, banks["numpy"].means)
        close(banks["rust"].covs, banks["numpy"].covs)
    fr = banks["rust"].forecast(9, return_lambda_max=True)
    fq = banks["numpy"].forecast(9, return_lambda_max=True)
    for a, b in zip(fr, fq):
        close(a, b)


def test_kalman_forecast_agrees_on_non_contiguous_inputs():
    means, covs = random_bank_arrays(10, seed=1)
    bank_r = cc.KalmanBank(means[::2], covs[::2], 0.05, backend="rust")
    bank_q = cc.KalmanBank(np.ascontiguousarray(means[::2]), np.ascontiguousarray(covs[::2]), 0.05, backend="numpy")
    for a, b in zip(bank_r.forecast(3, True), bank_q.forecast(3, True)):
        close(a, b)


def test_lambda_max_and_weights_agree():
    _, covs = random_bank_arrays(11, seed=3)
    pc = covs[:, :3, :3].reshape(11, 1, 3, 3).repeat(4, axis=1)
    close(cc.lambda_max(pc, backend="rust"), cc.lambda_max(pc, backend="numpy"))
    close(cc.paper_weights(pc, backend="rust"), cc.paper_weights(pc, backend="numpy"))


def test_parallel_paths_agree_above_the_threshold():
    """Sizes above the kernels' parallel threshold (m·n·p ≥ 2^15, ≥ 200 filters) take the
    multi-threaded path: same results."""
    m, n, p = 2, 300, 60
    rig = paper_rig(m, seed=9)
    obj = objects_near(rig, n, p, seed=9)
    w = weights_for(n, p, seed=9)
    state = random_state(rig, 9)
    close(cc.local_angles(rig, obj, backend="rust"), cc.local_angles(rig, obj, backend="numpy"))
    r = cc.build_milp(rig, state, obj, w, 0.02, backend="rust")
    q = cc.build_milp(rig, state, obj, w, 0.02, backend="numpy")
    np.testing.assert_array_equal(r.a_start, q.a_start)
    np.testing.assert_array_equal(r.a_index, q.a_index)
    for name in ("a_value", "col_lower", "col_upper", "row_lower", "row_upper", "col_cost"):
        close(getattr(r, name), getattr(q, name))
    means, covs = random_bank_arrays(250, seed=2)
    banks = [cc.KalmanBank(means, covs, 0.02, backend=b) for b in ("rust", "numpy")]
    for bank in banks:
        bank.predict()
    close(banks[0].covs, banks[1].covs)
    for a, b in zip(banks[0].forecast(30, True), banks[1].forecast(30, True)):
        close(a, b)


@pytest.mark.parametrize("m,n,p", SHAPES)
def test_fused_unwrap_equals_separate_unwrap(m, n, p):
    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=n + p)
    t0 = np.linspace(-7, 7, m)
    fused = cc.local_angles(rig, obj, backend="rust", theta0=t0)
    np.testing.assert_array_equal(fused, cc.unwrap_azimuth(cc.local_angles(rig, obj), t0))
    close(fused, cc.local_angles(rig, obj, backend="numpy", theta0=t0))


@pytest.mark.parametrize("m,p", [(1, 2), (3, 30), (2, 61)])
def test_reachable_angles_agree(m, p):
    rig = paper_rig(m)
    state = random_state(rig, seed=p)
    close(
        cc.reachable_angles(rig, state, p, 0.02, backend="rust"),
        cc.reachable_angles(rig, state, p, 0.02, backend="numpy"),
    )


@pytest.mark.parametrize("m,n,p", [(1, 1, 2), (2, 5, 30), (3, 4, 7)])
def test_milp_with_look_margins_agrees(m, n, p):
    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=n + p)
    w = weights_for(n, p, seed=p)
    state = random_state(rig, seed=m + n)
    rng = np.random.default_rng(1)
    # the same margin on both axes, and one per axis; some beyond the half view
    for lm in (rng.uniform(0, 0.2, (m, n, p)), rng.uniform(0, 0.2, (m, n, p, 2))):
        r = cc.build_milp(rig, state, obj, w, 0.02, backend="rust", look_margin=lm)
        q = cc.build_milp(rig, state, obj, w, 0.02, backend="numpy", look_margin=lm)
        np.testing.assert_array_equal(r.a_index, q.a_index)
        for name in ("a_value", "col_lower", "col_upper", "row_lower", "row_upper", "col_cost"):
            close(getattr(r, name), getattr(q, name))
        assert np.all(r.row_upper[r.layout.once_row(np.arange(n))] == 1)  # (40): once per cycle
    # a (m, n, p) margin is the (m, n, p, 2) one with equal axes
    same = cc.build_milp(rig, state, obj, w, 0.02, look_margin=np.repeat(lm[..., :1], 2, axis=-1))
    once = cc.build_milp(rig, state, obj, w, 0.02, look_margin=lm[..., 0])
    np.testing.assert_array_equal(same.row_upper, once.row_upper)
    np.testing.assert_array_equal(same.col_upper, once.col_upper)


@pytest.mark.parametrize("m,n,p,restarts", [(1, 1, 2, 0), (2, 6, 30, 3), (3, 4, 9, 2), (2, 0, 5, 1)])
def test_greedy_plan_agrees(m, n, p, restarts):
    from camcoord_rs.starts import greedy_accels

    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=n + p)
    w = weights_for(n, p, seed=p)
    state = random_state(rig, seed=m + n)
    model = cc.build_milp(rig, state, obj, w, 0.02)
    lm = np.full((m, n, p), 0.01)
    for look_margin in (None, lm):
        a = greedy_accels(model, rig, state, w, 0.02, 1e-6, look_margin, "rust", restarts=restarts, seed=7)
        b = greedy_accels(model, rig, state, w, 0.02, 1e-6, look_margin, "numpy", restarts=restarts, seed=7)
        close(a, b)
        # no time for restarts leaves the deterministic pass
        for backend in ("rust", "numpy"):
            quick = greedy_accels(
                model, rig, state, w, 0.02, 1e-6, look_margin, backend, restarts=restarts, seed=7, max_seconds=0.0
            )
            close(quick, greedy_accels(model, rig, state, w, 0.02, 1e-6, look_margin, backend, restarts=0))
