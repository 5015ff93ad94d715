"""Hostile input to the extension and to the public surface: wrong dtypes, non-contiguous and
negative-stride arrays, read-only and zero-size arrays, shapes that disagree, arbitrary values.
Every call either raises a clear error (a ValueError, TypeError or MemoryError that names an
argument) or returns what the same call on clean inputs returns; nothing panics or aborts."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import camcoord_rs as cc
from camcoord_rs import _core
from camcoord_rs.milp import look_half_views
from scenarios import examples, objects_near, paper_rig, weights_for

DT = 0.02


def _calls():
    """_core function -> (argument names, valid arguments), from a small instance."""
    rig = paper_rig(2)
    state = cc.CameraState(np.full((2, 2), 0.1), np.full((2, 2), 0.5), np.zeros((2, 2)))
    n, p = 3, 6
    obj, w = objects_near(rig, n, p), weights_for(n, p)
    cams = rig.camera_positions(p)
    model = cc.build_milp(rig, state, obj, w, DT)
    lay = model.layout
    allowed = model.col_upper[lay.b_all] > 0
    half = look_half_views(rig.fov, 1e-6, None, lay.m, lay.n, lay.p)
    means = np.random.default_rng(0).normal(size=(n, 9))
    covs = np.tile(np.eye(9), (n, 1, 1))
    rate = np.full((2, 2), 10.0)
    return {
        "local_angles": (("camera_positions", "mount", "objects", "theta0"), (cams, rig.mount, obj, np.zeros(2))),
        "unwrap_azimuth": (("angles", "theta0"), (model.angles, np.ones(2))),
        "build_milp": (
            ("camera_positions", "mount", "fov", "bounds", "initial", "objects", "weights", "dt", "fov_margin"),
            (cams, rig.mount, rig.fov, rig.bounds, state.stacked(), obj, w, DT, 1e-6),
        ),
        "kalman_predict": (("means", "covs", "dt", "accel_noise_var"), (means, covs, DT, 0.1)),
        "kalman_update": (
            ("means", "covs", "mask", "z", "meas_var"),
            (means, covs, np.array([True, False, True]), np.ones((n, 3)), 1e-3),
        ),
        "kalman_forecast": (("means", "covs", "dt", "accel_noise_var", "steps"), (means, covs, DT, 0.1, 4)),
        "lambda_max": (("mats",), (covs[:, :3, :3] * np.arange(1, n + 1)[:, None, None],)),
        "reachable_angles": (("bounds", "initial", "dt", "steps"), (rig.bounds, state.stacked(), DT, p)),
        "greedy_plan": (
            (
                "angles",
                "allowed",
                "half",
                "weights",
                "bounds",
                "initial",
                "dt",
                "wait_penalty",
                "reverse",
                "restarts",
                "alpha",
                "seed",
                "max_seconds",
            ),
            (model.angles, allowed, half, w, rig.bounds, state.stacked(), DT, 0.1, False, 3, 0.3, 1, np.inf),
        ),
        "reach_plan": (
            (
                "angles",
                "allowed",
                "half",
                "weights",
                "bounds",
                "initial",
                "dt",
                "seed",
                "max_seconds",
                "max_stale",
                "max_rounds",
                "restart_after",
                "threads",
                "threshold",
            ),
            (model.angles, allowed, half, w, rig.bounds, state.stacked(), DT, 3, np.inf, 5, 20, 4, 1, 0.0),
        ),
        "tour_arrivals": (
            ("angles", "due", "todo", "start_angles", "start_rates", "rate", "acc", "tol", "dt", "sweeps"),
            (
                model.angles,
                np.array([3, 10, 50]),
                np.ones(n, dtype=bool),
                state.angles,
                state.rates,
                rate,
                np.full((2, 2), 100.0),
                np.full((2, 2), 0.03),
                DT,
                2,
            ),
        ),
    }


CALLS = _calls()


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b))


def _variants(x: np.ndarray):
    """Hostile versions of a valid array: (name, array, whether the values are the same)."""
    yield "fortran order", np.asfortranarray(x), True
    yield "negative strides", np.flip(np.flip(x).copy()), True
    if x.ndim:
        yield "every other element", np.repeat(x, 2, axis=0)[::2], True
    read_only = x.copy()
    read_only.flags.writeable = False
    yield "read-only", read_only, True
    yield (
        "float32" if x.dtype != np.float32 else "float64",
        x.astype(np.float32 if x.dtype != np.float32 else float),
        False,
    )
    yield "int64", x.astype(np.int64), False
    yield "object", x.astype(object), False
    yield "one axis more", x[None], False
    if x.ndim:
        yield "one axis less", x[0], False
        yield "first axis shorter", x[:-1] if len(x) > 1 else x[:0], False
        yield "zero-size", x[:0], False
    yield "a list", x.tolist(), False


def _names_an_argument(err: BaseException, names) -> bool:
    text = " ".join([str(err), *getattr(err, "__notes__", [])])
    return any(name in text for name in names)


@pytest.mark.parametrize("function", sorted(CALLS))
def test_hostile_arrays_give_a_clear_error_or_the_clean_result(function):
    names, args = CALLS[function]
    fn = getattr(_core, function)
    reference = fn(*args)
    for position, value in enumerate(args):
        if not isinstance(value, np.ndarray):
            continue
        for variant, hostile, same_values in _variants(value):
            call = list(args)
            call[position] = hostile
            try:
                out = fn(*call)
            except (ValueError, TypeError, MemoryError) as err:
                assert _names_an_argument(err, names), (function, names[position], variant, err)
                continue
            except BaseException as err:  # a PanicException (a Rust panic) or worse
                pytest.fail(f"{function}({names[position]}: {variant}) raised {type(err).__name__}: {err}")
            if same_values:  # the same numbers in another memory layout: the same result
                assert _same(out, reference), (function, names[position], variant)


def test_zero_sizes_are_handled_or_refused_clearly():
    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    model = cc.build_milp(rig, state, np.zeros((0, 5, 3)), np.zeros((0, 5)), DT)
    assert model.layout.n == 0 and model.num_col == 6 * 2 * 5
    plan = cc.plan(rig, state, np.zeros((0, 5, 3)), np.zeros((0, 5)), DT, time_limit=0.1)
    assert plan.sees.shape == (2, 0, 5)
    bank = cc.KalmanBank(np.zeros((0, 9)), np.zeros((0, 9, 9)), DT)
    assert bank.forecast(3)[0].shape == (0, 3, 3)
    assert cc.lambda_max(np.zeros((0, 3, 3))).shape == (0,)
    with pytest.raises(ValueError, match="objects: need at least one planning step"):
        cc.build_milp(rig, state, np.zeros((2, 0, 3)), np.zeros((2, 0)), DT)
    with pytest.raises(ValueError, match="positions: need at least one camera"):
        cc.CameraRig(np.zeros((0, 3)), np.zeros((0, 2)), (0.2, 0.2), 1.0, 1.0, 1.0)


def test_thread_counts_hiGHS_cannot_start_are_refused_before_any_solve():
    # HiGHS aborts the process when the system refuses it a thread (near 100 000 here), so the
    # count is refused by name up front, through every way in.
    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    obj, w = objects_near(rig, 2, 5), weights_for(2, 5)
    for bad in (257, 100_000, 10**12, -1):
        with pytest.raises(ValueError, match="threads"):
            cc.plan(rig, state, obj, w, DT, time_limit=1.0, threads=bad)
        with pytest.raises(ValueError, match="highs: option 'threads'"):
            cc.plan(rig, state, obj, w, DT, time_limit=1.0, options=cc.SolverOptions(highs={"threads": bad}))
        with pytest.raises(ValueError, match="threads: must be an integer from 0 to 256"):
            cc.solve_model(cc.build_milp(rig, state, obj, w, DT), 1.0, threads=bad)
    assert cc.plan(rig, state, obj, w, DT, time_limit=1.0, threads=256).status == "optimal"


def test_step_durations_outside_a_microsecond_to_an_hour_are_refused_everywhere():
    # past them the powers of dt in the braking rows and the covariances overflow or vanish
    rig = paper_rig(2)
    state = cc.CameraState.zeros(2)
    obj, w = objects_near(rig, 2, 5), weights_for(2, 5)
    bank = cc.KalmanBank(np.zeros((2, 9)), np.tile(np.eye(9), (2, 1, 1)), DT)
    for bad in (1.9e153, 3600.5, 9e-7, 5e-324):
        for make in (
            lambda dt: cc.plan(rig, state, obj, w, dt, time_limit=0.05),
            lambda dt: cc.build_milp(rig, state, obj, w, dt),
            lambda dt: cc.KalmanBank(np.zeros((2, 9)), np.tile(np.eye(9), (2, 1, 1)), dt),
            lambda dt: cc.RecedingHorizon(rig, bank, dt),
        ):
            with pytest.raises(ValueError, match="dt: must be a step of 1e-06 s to 3600 s"):
                make(bad)
    for good in (1e-6, 3600.0):
        assert cc.plan(rig, state, obj, w, good, time_limit=0.05).angles.shape == (2, 5, 2)


values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.lists(st.floats(-1e9, 1e9), max_size=4),
    st.builds(np.zeros, st.tuples(st.integers(0, 3), st.integers(0, 3))),
)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(
        [
            "objects",
            "weights",
            "dt",
            "time_limit",
            "work_limit",
            "look_margin",
            "fov_margin",
            "warm_starts",
            "reach_start",
            "mip_rel_gap",
            "threads",
            "solver",
            "neighbourhood",
            "backend",
            "state",
        ]
    ),
    values,
)
def test_the_public_planner_refuses_any_bad_argument_by_name(name, value):
    rig = paper_rig(2)
    args = dict(
        rig=rig,
        state=cc.CameraState.zeros(2),
        objects=objects_near(rig, 2, 5),
        weights=weights_for(2, 5),
        dt=DT,
        time_limit=0.05,
    )
    args[name] = value
    try:
        plan = cc.plan(**args)
    except (ValueError, TypeError) as err:
        assert name in str(err) or name in " ".join(getattr(err, "__notes__", [])) or "state" in str(err), err
        return
    assert plan.angles.shape == (2, 5, 2)  # a value that happens to be valid: a valid plan
