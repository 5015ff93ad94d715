"""Several looks per object and cycle, with a diminishing reward (max_looks, look_decay)."""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs.milp import DEFAULT_FOV_MARGIN, look_costs
from camcoord_rs.policy import ImprovedPolicy
from camcoord_rs.solve import plan_value
from checks import assert_plan_valid
from scenarios import objects_near, paper_rig, weights_for

DT = 0.02


def test_plan_value_pays_each_further_look_less():
    sees = np.zeros((1, 1, 5), dtype=bool)
    sees[0, 0, [0, 2, 4]] = True
    w = np.array([[10.0, 5.0, 8.0, 5.0, 1.0]])
    # costs (0, 5, 7.5) from the best weight 10: the looks at 10, 8, 1 gain 10, 3 and -6.5
    assert plan_value(sees, w, max_looks=3, look_decay=0.5) == pytest.approx(13.0)
    assert plan_value(sees, w, max_looks=3, look_decay=1.0) == pytest.approx(19.0)
    assert plan_value(sees, w, max_looks=3, look_decay=0.0) == pytest.approx(plan_value(sees, w))
    np.testing.assert_allclose(look_costs(w, 3, 0.5), [[0.0, 5.0, 7.5]])


def small_instance(seed):
    rig = paper_rig(2, seed=seed)
    obj = objects_near(rig, 4, 16, seed=seed, spread=15.0)
    w = weights_for(4, 16, seed=seed)
    return rig, cc.CameraState.zeros(2), obj, w


@pytest.mark.parametrize("seed", [0, 1])
def test_the_model_optimum_is_what_plan_value_pays(seed):
    rig, state, obj, w = small_instance(seed)
    optimum = {}
    for decay in (0.0, 0.5, 1.0):
        plan = cc.plan(rig, state, obj, w, DT, time_limit=60, mip_rel_gap=0.0, max_looks=3, look_decay=decay)
        assert plan.status == "optimal"
        assert_plan_valid(plan, rig, state, obj, DT)
        # the solver's objective is the diminishing reward recomputed from the plan's geometry
        assert plan.objective == pytest.approx(plan.solver_objective, rel=1e-6, abs=1e-6)
        assert plan.objective == pytest.approx(plan_value(plan.sees, w, 3, decay), rel=1e-9)
        optimum[decay] = plan.objective
    once = cc.plan(rig, state, obj, w, DT, time_limit=60, mip_rel_gap=0.0).objective
    assert optimum[0.0] == pytest.approx(once, rel=1e-6)  # further looks worth nothing: (40) as written
    assert once <= optimum[0.5] <= optimum[1.0] + 1e-6


def test_look_slacks_exist_only_when_a_later_look_earns_less():
    rig, state, obj, w = small_instance(0)
    full = cc.build_milp(rig, state, obj, w, DT, max_looks=3)
    decayed = cc.build_milp(rig, state, obj, w, DT, max_looks=3, look_decay=0.5)
    assert full.num_col == full.layout.num_col
    assert decayed.num_col == decayed.layout.num_col + 4 * 2
    once = decayed.row_upper[decayed.layout.once_row(np.arange(4))]
    np.testing.assert_array_equal(once, 1.0)
    cols = decayed.look_slack(np.arange(4)[:, None], np.arange(1, 3)[None, :])
    np.testing.assert_allclose(-decayed.col_cost[cols], look_costs(w, 3, 0.5)[:, 1:])


def test_a_trajectory_start_is_feasible_and_earns_its_value():
    rig, state, obj, w = small_instance(1)
    model = cc.build_milp(rig, state, obj, w, DT, max_looks=3, look_decay=0.6)
    plan = cc.plan(rig, state, obj, w, DT, time_limit=30, max_looks=3, look_decay=0.6)
    x = model.solution_from_trajectory(plan.angles, plan.rates, plan.accels, w, rig.fov, DEFAULT_FOV_MARGIN)
    rows = np.repeat(np.arange(model.num_col), np.diff(model.a_start))
    activity = np.zeros(model.num_row)
    np.add.at(activity, model.a_index, model.a_value * x[rows])
    assert np.all(activity <= model.row_upper + 1e-9) and np.all(activity >= model.row_lower - 1e-9)
    assert np.all(x >= model.col_lower - 1e-12) and np.all(x <= model.col_upper + 1e-12)
    looks = (x[model.layout.b_all] > 0.5)[None].any(axis=1)  # what the start sees, (1, n, p)
    assert float(model.col_cost @ x) == pytest.approx(plan_value(looks, w, 3, 0.6), rel=1e-9)
    assert plan_value(looks, w, 3, 0.6) > plan_value(looks, w)  # some object is paid twice


def test_look_decay_outside_zero_one_is_refused():
    rig, state, obj, w = small_instance(0)
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="look_decay"):
            cc.build_milp(rig, state, obj, w, DT, max_looks=2, look_decay=bad)
    with pytest.raises(ValueError, match="look_decay"):
        ImprovedPolicy(look_decay=2.0)
    sees = np.ones((2, 4, 16), dtype=bool)
    with pytest.raises(ValueError, match="look_decay"):
        plan_value(sees, w, max_looks=2, look_decay=1.5)
    with pytest.raises(ValueError, match="max_looks"):
        plan_value(sees, w, max_looks=0)
