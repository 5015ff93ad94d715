"""The look-set search on reachable sets (``reach.rs``, ``_numpy/reach.py``): its windows against
an LP, its plans valid and making the looks they claim, against HiGHS's optimum on small
instances, and the Rust kernel against its NumPy twin."""

import math

import numpy as np
import pytest
from checks import assert_plan_valid, axis_window_lp, kinematically_feasible
from test_parity import close, random_state

import camcoord_rs as cc
from camcoord_rs import _core
from camcoord_rs._numpy import reach as np_reach
from camcoord_rs._numpy.reach import NO_ROUND_LIMIT
from camcoord_rs.candidates import candidate, plan_valuer, value_of_seen
from camcoord_rs.milp import look_half_views
from camcoord_rs.starts import reach_accels
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def random_axis(rng):
    """An axis (limits, initial state) and 1-3 look intervals somewhere within its reach."""
    lim = np.array([[-3.0, 3.0], [-2.0, 2.0], [-10.0, 10.0]]) * rng.uniform(0.3, 1.0, (3, 1))
    init = (rng.uniform(*lim[0]) * 0.5, rng.uniform(*lim[1]), rng.uniform(*lim[2]))
    return lim, init


@pytest.mark.parametrize("seed", range(12))
def test_windows_are_the_lp_range_of_each_step(seed):
    """Per step, the window is the range of angles feasible trajectories take there (two LPs per
    step), and the sets are empty exactly when the LP has no trajectory."""
    rng = np.random.default_rng(seed)
    lim, init = random_axis(rng)
    p = int(rng.integers(2, 16))
    ax = np_reach.AxisModel(DT, lim[0], lim[1], lim[2], *init)
    cx = [(-math.inf, math.inf)] + [tuple(lim[0])] * (p - 1)
    # looks near a drifting path, some of them out of reach
    looked = set()
    for _ in range(int(rng.integers(1, 4))):
        k = int(rng.integers(1, p))
        centre = init[0] + init[1] * DT * k + rng.normal(0, 0.004 * k)
        half = rng.uniform(0.001, 0.02)
        cx[k] = (max(cx[k][0], centre - half), min(cx[k][1], centre + half))
        looked.add(k)
    ok, _, bwd, windows = np_reach.compute_axis(ax, cx)
    lp = [axis_window_lp(DT, lim, init, cx, k) for k in range(p)]
    assert ok == (lp[0] is not None), (ok, lp[0])
    if ok:
        for k in range(p):
            assert windows[k] == pytest.approx(lp[k], abs=1e-7), k
        # one trajectory through the sets meets every constraint
        centres = [0.5 * (cx[k][0] + cx[k][1]) if k in looked else None for k in range(p)]
        acc = np_reach.extract_axis(ax, bwd, centres)
        x, v = init[0], init[1]
        for k in range(p):
            assert cx[k][0] - 1e-9 <= x <= cx[k][1] + 1e-9
            assert k == 0 or lim[1][0] - 1e-9 <= v <= lim[1][1] + 1e-9
            assert lim[2][0] <= acc[k] <= lim[2][1] or k == 0
            x, v = x + DT * v + 0.5 * DT * DT * acc[k], v + DT * acc[k]
        assert acc[0] == init[2]


def _search_inputs(m, n, p, seed):
    rig = paper_rig(m, seed=m)
    obj = objects_near(rig, n, p, seed=seed)
    w = weights_for(n, p, seed=seed)
    state = random_state(rig, seed) if seed % 2 else cc.CameraState.zeros(m)
    model = cc.build_milp(rig, state, obj, w, DT)
    return rig, state, obj, w, model


def _looks_value(model, rig, weights, accels, state, fov_margin):
    """What a trajectory's own looks inside the shrunk views earn (the model's objective)."""
    cand = candidate(rig, state, accels, DT, model, plan_valuer(weights), "reach")
    assert cand is not None, "the search's trajectory breaks the kinematics"
    x = model.solution_from_trajectory(cand.angles, cand.rates, cand.accels, weights, rig.fov, fov_margin)
    looks = x[model.layout.b_all].reshape(model.layout.m, model.layout.n, model.layout.p) > 0.5
    return cand, value_of_seen(looks.any(axis=0), weights)


@pytest.mark.parametrize("seed", range(5))
def test_search_plans_are_valid_make_their_looks_and_reach_the_optimum(seed):
    """On small instances (HiGHS proves the optimum in a moment) the search's look set earns
    the optimum, its trajectory is valid and makes every look it claims (else the windows would
    be too wide), and nothing it claims exceeds the optimum."""
    from camcoord_rs.milp import DEFAULT_FOV_MARGIN

    rig, state, obj, w, model = _search_inputs(2, 4, 10, seed)
    lay = model.layout
    half = look_half_views(rig.fov, DEFAULT_FOV_MARGIN, None, lay.m, lay.n, lay.p)
    allowed = model.col_upper[lay.b_all] > 0
    accels, value, rounds = _core.reach_plan(
        model.angles, allowed, half, w, rig.bounds, state.stacked(), DT, 3, math.inf, 300, NO_ROUND_LIMIT, 50, 1, 0.0
    )
    assert rounds >= 300
    cand, made = _looks_value(model, rig, w, accels, state, DEFAULT_FOV_MARGIN)
    assert made >= value - 1e-9
    best = cc.plan(
        rig, state, obj, w, DT, time_limit=30, mip_rel_gap=0.0, greedy=False, reach=False, neighbourhood=False
    )
    assert best.status == "optimal"
    assert value <= best.solver_objective + 1e-6
    assert value == pytest.approx(best.solver_objective, rel=1e-9)
    plan = cc.plan(rig, state, obj, w, DT, time_limit=0.3)
    assert_plan_valid(plan, rig, state, obj, DT)


def _offsets_from_middles(ax, acc, iv):
    """Per step with a look, the distance of the axis's trajectory from the middle of the looks'
    interval there, in shares of its half width."""
    q, out = (ax.x0, ax.v0), []
    for k, a in enumerate(acc):
        if iv[k] is not None:
            lo, hi = iv[k]
            out.append(abs(q[0] - 0.5 * (lo + hi)) / (0.5 * (hi - lo)))
        q = ax.forward(q, a)
    return np.array(out)


def test_the_returned_trajectory_centres_its_looks_as_far_as_they_allow():
    """The search's sets only promise each look's edge; the returned trajectory shrinks the
    looks' intervals toward their middles as far as they still fit (one share for all, then each
    look further), so its worst-placed look on each axis lies no farther from the middle than
    that of the trajectory through the unshrunk sets (to the bisection's resolution: the latter
    fits the share it leaves), every look stays inside its interval, and on dense look sets
    many lie nearer the middle."""
    from camcoord_rs.milp import DEFAULT_FOV_MARGIN

    resolution = np_reach.CENTRING_MAX / 2**np_reach.CENTRING_ITERATIONS
    gained = 0.0
    for seed in range(4):
        rig, state, obj, w, model = _search_inputs(2, 6, 20, seed)
        lay = model.layout
        half = look_half_views(rig.fov, DEFAULT_FOV_MARGIN, None, lay.m, lay.n, lay.p)
        allowed = model.col_upper[lay.b_all] > 0
        ls = np_reach.LookSet(model.angles, allowed, half, w, rig.bounds, state.stacked(), DT)
        ls.recreate(None, 0.0)  # the deterministic greedy insertion: a dense set
        for i in range(lay.m):
            for axis in range(2):
                iv = ls.look_intervals(i, axis)
                if all(c is None for c in iv):
                    continue
                ax = ls.axes[i][axis]
                centres = [None if c is None else 0.5 * (c[0] + c[1]) for c in iv]
                plain = _offsets_from_middles(ax, np_reach.extract_axis(ax, ls.sets[i][axis], centres), iv)
                bwd, mids = ls.centred_sets(i, axis)
                assert mids == centres
                centred = _offsets_from_middles(ax, np_reach.extract_axis(ax, bwd, mids), iv)
                assert centred.max() <= 1 + 1e-9 and plain.max() <= 1 + 1e-9
                assert centred.max() <= max(plain.max(), 1 - np_reach.CENTRING_MAX) + resolution + 1e-9
                gained += float(np.sum(plain - centred))
    assert gained > 1.0


def test_a_camera_at_its_limits_still_gets_a_valid_plan():
    """Rates at their bounds and an angle at its cable limit: the sets still hold a trajectory
    (braking along the bound), and the search's plan keeps inside every limit."""
    rig, _, obj, w, _ = _search_inputs(2, 5, 20, 0)
    lim = rig.angle_limits
    # full rate toward the bound, just far enough from it to stop in time
    state = cc.CameraState(
        np.stack([lim[:, 0, 1] - 0.75, lim[:, 1, 0] + 0.75], axis=1),
        np.stack([rig.rate_limits[:, 0, 1], rig.rate_limits[:, 1, 0]], axis=1),
        np.zeros((2, 2)),
    )
    assert kinematically_feasible(rig, state, 20, DT)
    model = cc.build_milp(rig, state, obj, w, DT)
    for backend in ("rust", "numpy"):
        accels = reach_accels(model, rig, state, w, DT, 1e-6, max_seconds=math.inf, max_stale=5, backend=backend)
        assert accels is not None
        cand = candidate(rig, state, accels, DT, model, plan_valuer(w), "reach")
        assert cand is not None
        assert cand.angles[0, :, 0].max() <= lim[0, 0, 1] + 1e-9 and cand.angles[0, :, 1].min() >= lim[0, 1, 0] - 1e-9


def test_no_plan_when_no_trajectory_stays_inside():
    rig, _, obj, w, _ = _search_inputs(1, 2, 8, 0)
    # full rate into the bound, accelerating further: no acceleration can stop it in time
    state = cc.CameraState(
        np.array([[rig.angle_limits[0, 0, 1] - 1e-4, 0.0]]),
        np.array([[rig.rate_limits[0, 0, 1], 0.0]]),
        np.array([[rig.accel_limits[0, 0, 1], 0.0]]),
    )
    model = cc.build_milp(rig, state, obj, w, DT)
    for backend in ("rust", "numpy"):
        assert reach_accels(model, rig, state, w, DT, 1e-6, max_seconds=math.inf, max_stale=5, backend=backend) is None


# (m, n, p): one camera, one object, two steps, one step, no objects, several cameras
SHAPES = [(1, 1, 2), (2, 5, 17), (3, 4, 7), (1, 0, 5), (4, 3, 2), (2, 1, 1), (2, 6, 11)]


@pytest.mark.parametrize("m,n,p", SHAPES)
@pytest.mark.parametrize("limit", [dict(max_stale=12), dict(max_stale=10**9, max_rounds=7, threshold=0.2)])
def test_search_agrees_with_its_numpy_twin(m, n, p, limit):
    """With a limit on rounds (in a row without improvement, or in all, where the accepting
    threshold falls over the rounds) instead of a deadline the two backends make the same
    decisions: the same plan, bit for bit (parity checked to 1e-12)."""
    rig, state, obj, w, model = _search_inputs(m, n, p, m + n + p)
    lm = np.full((m, n, p), 0.005)
    for margin in (None, lm):
        plans = [
            reach_accels(
                model,
                rig,
                state,
                w,
                DT,
                1e-6,
                margin,
                seed=5,
                max_seconds=math.inf,
                **limit,
                restart_after=4,
                threads=2,
                backend=b,
            )
            for b in ("rust", "numpy")
        ]
        assert plans[0] is not None
        close(plans[0], plans[1])


@pytest.mark.parametrize("m,n,p", SHAPES)
def test_search_from_a_start_agrees_with_its_numpy_twin(m, n, p):
    """A start of random looks (most beyond reach or worthless together) is made in the same
    order, the same ones skipped, by both backends: the same plan, bit for bit."""
    rig, state, obj, w, model = _search_inputs(m, n, p, 2 * m + n + p)
    start = np.random.default_rng(m * n * p).random((m, n, p)) < 0.3
    plans = [
        reach_accels(
            model,
            rig,
            state,
            w,
            DT,
            1e-6,
            seed=5,
            max_seconds=math.inf,
            max_stale=10**9,
            max_rounds=3,
            restart_after=2,
            threads=2,
            backend=b,
            start=start,
        )
        for b in ("rust", "numpy")
    ]
    assert plans[0] is not None
    close(plans[0], plans[1])


@pytest.mark.parametrize("seed", range(4))
def test_a_search_started_from_a_better_plan_keeps_it(seed):
    """Started from the looks of a long search's plan, a search without a single round earns at
    least what that plan earns, where the same search started afresh earns less (so the start
    is made, not ignored); looks no camera can make are skipped, not fatal."""
    rig, state, obj, w, model = _search_inputs(2, 12, 24, seed)
    lay = model.layout
    run = dict(seed=1, max_seconds=math.inf, max_stale=10**9, restart_after=20)
    long = reach_accels(model, rig, state, w, DT, 1e-6, max_rounds=300, threads=2, **run)
    _, long_value = _looks_value(model, rig, w, long, state, 1e-6)
    cand = candidate(rig, state, long, DT, model, plan_valuer(w), "reach")
    x = model.solution_from_trajectory(cand.angles, cand.rates, cand.accels, w, rig.fov, 1e-6)
    looks = x[lay.b_all].reshape(lay.m, lay.n, lay.p) > 0.5
    # plus looks out of reach: every object at every step by camera 0
    start = looks.copy()
    start[0] = True
    for backend in ("rust", "numpy"):
        fresh = reach_accels(model, rig, state, w, DT, 1e-6, max_rounds=0, threads=1, backend=backend, **run)
        kept = reach_accels(
            model, rig, state, w, DT, 1e-6, max_rounds=0, threads=1, backend=backend, start=looks, **run
        )
        _, fresh_value = _looks_value(model, rig, w, fresh, state, 1e-6)
        _, kept_value = _looks_value(model, rig, w, kept, state, 1e-6)
        assert fresh_value < long_value - 1e-6, "the instance must leave the greedy insertion something to gain"
        assert kept_value >= long_value - 1e-9
        noisy = reach_accels(
            model, rig, state, w, DT, 1e-6, max_rounds=0, threads=1, backend=backend, start=start, **run
        )
        cand = candidate(rig, state, noisy, DT, model, plan_valuer(w), "reach")
        assert cand is not None, "a start with impossible looks still gives a valid plan"


def test_search_rejects_bad_arguments():
    rig, state, obj, w, model = _search_inputs(2, 3, 6, 0)
    lay = model.layout
    half = look_half_views(rig.fov, 1e-6, None, lay.m, lay.n, lay.p)
    allowed = model.col_upper[lay.b_all] > 0
    args = [model.angles, allowed, half, w, rig.bounds, state.stacked(), DT, 0, 1.0, 10, NO_ROUND_LIMIT, 5, 1, 0.0]
    for at, bad, word in ((3, w[:, :2], "weights"), (8, -1.0, "max_seconds"), (13, 1.5, "threshold"), (6, 0.0, "dt")):
        wrong = list(args)
        wrong[at] = bad
        with pytest.raises(ValueError, match=word):
            _core.reach_plan(*wrong)
    inverted = rig.bounds.copy()
    inverted[0, 2, 0] = inverted[0, 2, 0][::-1]
    wrong = list(args)
    wrong[4] = inverted
    with pytest.raises(ValueError, match="bounds"):
        _core.reach_plan(*wrong)
    with pytest.raises(ValueError, match="backend"):
        reach_accels(model, rig, state, w, DT, 1e-6, backend="gpu")
    for backend in ("rust", "numpy"):
        for bad in (np.zeros((lay.m, lay.n, lay.p + 1), dtype=bool), np.zeros((lay.m, lay.n, lay.p))):
            with pytest.raises(ValueError, match="start"):
                reach_accels(model, rig, state, w, DT, 1e-6, backend=backend, start=bad)
    with pytest.raises(ValueError, match="start"):
        _core.reach_plan(*args, np.zeros((lay.m + 1, lay.n, lay.p), dtype=bool))
    with pytest.raises(ValueError, match="reach_start"):
        cc.plan(rig, state, obj, w, DT, time_limit=0.3, reach=False, reach_start=np.zeros((lay.m, lay.n, lay.p), bool))
    nan = w.copy()
    nan[0, 0] = np.nan
    wrong = list(args)
    wrong[3] = nan
    with pytest.raises(ValueError, match="finite"):
        _core.reach_plan(*wrong)


def test_plan_with_a_work_limit_returns_the_same_valid_plan_every_time():
    """plan(work_limit=R): a fixed amount of search, no solver, so the same plan however long it
    takes; more rounds never earn less than fewer (the search keeps its best)."""
    rig, state, obj, w, _ = _search_inputs(2, 12, 30, 7)
    plans = [cc.plan(rig, state, obj, w, DT, time_limit=1e-3, work_limit=25) for _ in range(2)]
    np.testing.assert_array_equal(plans[0].accels, plans[1].accels)
    assert plans[0].status == "fallback:skipped: work limit" and plans[0].source.startswith("warm_start:")
    assert_plan_valid(plans[0], rig, state, obj, DT)
    assert plans[0].objective >= cc.plan(rig, state, obj, w, DT, work_limit=1).objective - 1e-9
    with pytest.raises(ValueError, match="neighbourhood: a work limit runs no solver"):
        cc.plan(rig, state, obj, w, DT, work_limit=5, neighbourhood=True)
    with pytest.raises(ValueError, match="work_limit: expected an integer, got 2.5"):
        cc.plan(rig, state, obj, w, DT, work_limit=2.5)
