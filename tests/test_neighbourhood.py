"""Large-neighbourhood search for real-time budgets (neighbourhood.solve_neighbourhoods)."""

import numpy as np
import pytest
from checks import assert_plan_valid

import camcoord_rs as cc
from camcoord_rs import bench, planner
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def test_restriction_keeps_exactly_the_looks_near_the_path():
    rig = paper_rig(2)
    obj = objects_near(rig, 5, 12, seed=3)
    w = weights_for(5, 12)
    state = cc.CameraState.zeros(2)
    model = cc.build_milp(rig, state, obj, w, DT)
    path = np.zeros((2, 12, 2))
    sub = model.restricted(path, 0.2)
    lay = model.layout
    cols = lay.b(*np.ix_(np.arange(2), np.arange(5), np.arange(12)))
    near = np.all(np.abs(model.angles) <= 0.2, axis=-1)
    np.testing.assert_array_equal(sub.col_upper[cols], np.where(near, model.col_upper[cols], 0.0))
    rest = np.ones(model.num_col, dtype=bool)
    rest[cols.ravel()] = False
    np.testing.assert_array_equal(sub.col_upper[rest], model.col_upper[rest])  # nothing else changes
    assert sub.a_value is model.a_value  # the matrix is shared, not copied


def test_restricted_optimum_is_feasible_and_no_better_and_the_trivial_bound_holds():
    rig = paper_rig(2)
    obj = objects_near(rig, 6, 30, seed=1)
    w = weights_for(6, 30, seed=1)
    state = cc.CameraState.zeros(2)
    model = cc.build_milp(rig, state, obj, w, DT)
    full = cc.solve_model(model, 30.0, 0.0)
    assert full.status == "optimal"
    assert model.trivial_bound(w) >= full.objective - 1e-6
    sub = model.restricted(np.zeros((2, 30, 2)), 0.3)
    part = cc.solve_model(sub, 30.0, 0.0)
    assert part.status == "optimal"
    assert part.objective <= full.objective + 1e-6
    # a solution of the restriction satisfies every row and bound of the full model
    x = part.col_value
    assert np.all(x >= model.col_lower - 1e-6) and np.all(x <= model.col_upper + 1e-6)
    import scipy.sparse as sp

    a = sp.csc_matrix((model.a_value, model.a_index, model.a_start), shape=(model.num_row, model.num_col))
    rows = a @ x
    assert np.all(rows <= model.row_upper + 1e-6) and np.all(rows >= model.row_lower - 1e-6)


def test_real_time_plan_searches_neighbourhoods_and_beats_its_start(monkeypatch):
    # Budgets up to SHORT_BUDGET count as real time; the largest one leaves the searches the most
    # room, so a loaded machine (CI) does not decide what the assertions see.
    budget = planner.SHORT_BUDGET
    i = bench.make_inputs(2, 20, 30, seed=5)
    # from the greedy start alone (the look search's plan is rarely beaten in real time)
    greedy_only = cc.plan(
        i.rig, i.state, i.positions, i.weights, DT, time_limit=budget, neighbourhood=False, reach=False
    )
    searched = cc.plan(i.rig, i.state, i.positions, i.weights, DT, time_limit=budget, reach=False)
    assert searched.status == "neighbourhood" and searched.source == "solver"
    assert_plan_valid(searched, i.rig, i.state, i.positions, DT)
    assert searched.objective >= greedy_only.objective - 1e-9
    assert searched.bound >= searched.objective
    assert 0 <= searched.gap < 1
    # With the look search's start, a real-time budget still runs the neighbourhood search from
    # it. How far that search gets in what the look search leaves of the budget depends on the
    # machine's load, so the spy gives it a fixed extra second: the assertions are about what it
    # returns, not about the clock. The look search gets a third of the budget, not 85 %: on a
    # loaded machine (two simulations beside this test on 2 cores) it overran its share, the model
    # and the search took the whole budget, and the neighbourhood search was skipped before the spy
    # could extend it (with 0.3 s and with 1 s).
    starts = []
    search = planner.solve_neighbourhoods

    def with_time(prep, deadline, *args):
        starts.append((prep.incumbent.source, prep.incumbent.value))
        return search(prep, deadline + 1.0, *args)

    monkeypatch.setattr(planner, "solve_neighbourhoods", with_time)
    monkeypatch.setattr(planner, "REACH_TIME_SHARE", 0.3)
    with_reach = cc.plan(i.rig, i.state, i.positions, i.weights, DT, time_limit=budget)
    assert [source for source, _ in starts] == ["warm_start:reach"]
    assert with_reach.status == "neighbourhood"
    assert with_reach.source in ("solver", "warm_start:reach")
    assert with_reach.objective >= starts[0][1] - 1e-9
    assert_plan_valid(with_reach, i.rig, i.state, i.positions, DT)
    monkeypatch.undo()
    # the whole model for a long budget is still the default
    assert (
        cc.plan(i.rig, i.state, i.positions, i.weights, DT, time_limit=1.5, highs={"mip_max_nodes": 1}).status
        != "neighbourhood"
    )


def test_neighbourhood_needs_a_start_and_falls_back_to_the_whole_model():
    rig = paper_rig(1)
    obj = objects_near(rig, 2, 10)
    # objects far overhead cannot be reached within 10 steps: no start earns anything, so the
    # whole model is solved
    far = obj + np.array([0.0, 500.0, 0.0])
    plan = cc.plan(rig, cc.CameraState.zeros(1), far, weights_for(2, 10), DT, time_limit=0.3)
    assert plan.status != "neighbourhood"


def test_restriction_and_bound_reject_bad_arguments():
    rig = paper_rig(2)
    obj, w = objects_near(rig, 3, 8), weights_for(3, 8)
    model = cc.build_milp(rig, cc.CameraState.zeros(2), obj, w, DT)
    for args, needle in [
        ((np.zeros((2, 7, 2)), 0.3), "camera_angles"),
        ((np.full((2, 8, 2), np.nan), 0.3), "camera_angles"),
        ((np.zeros((2, 8, 2)), 0.0), "radius"),
        ((np.zeros((2, 8, 2)), -1.0), "radius"),
    ]:
        with pytest.raises(ValueError, match=needle):
            model.restricted(*args)
    with pytest.raises(ValueError, match="weights"):
        model.trivial_bound(w[:, :5])
