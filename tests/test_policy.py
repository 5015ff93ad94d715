"""The improved mode's pieces (policy, weights, targets), each pinned against hand-computed values."""

import numpy as np
import pytest
from checks import assert_plan_valid

import camcoord_rs as cc
from camcoord_rs.geometry import in_view, local_angles
from camcoord_rs.options import ImprovedPolicy
from camcoord_rs.policy import cycle_inputs
from camcoord_rs.targets import boost_searched, search_targets, sweep_targets
from camcoord_rs.weights import angular_margin, executed_weights, near_factor
from scenarios import paper_rig

DT = 0.02


def one_camera_above_origin():
    return cc.CameraRig([[0.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]], (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)


def test_azimuth_margin_uses_the_horizontal_distance():
    rig = one_camera_above_origin()
    # one object 30 below and 40 to the side: distance 50, horizontal distance 40; λ = 0.25 (σ = 0.5)
    pos = np.array([[[40.0, 70.0, 0.0]]])
    lam = np.array([[0.25]])
    m = angular_margin(rig, pos, lam, sigmas=2.0, max_fraction=0.99)
    np.testing.assert_allclose(m[0, 0, 0], [2 * 0.5 / 50, 2 * 0.5 / 40])
    # right under the camera the azimuth is hopeless: the margin saturates at the cap
    under = angular_margin(rig, np.array([[[0.1, 70.0, 0.0]]]), lam, 1.0, 0.6)
    assert under[0, 0, 0, 1] == pytest.approx(0.6 * np.pi / 24)
    assert under[0, 0, 0, 0] == pytest.approx(0.5 / np.hypot(0.1, 30.0))
    # a fixed minimum margin lifts the small one only
    floor = angular_margin(rig, pos, lam, sigmas=2.0, max_fraction=0.99, min_fraction=0.18)
    np.testing.assert_allclose(floor[0, 0, 0], [0.18 * np.pi / 24, 2 * 0.5 / 40])


def test_executed_weights_log_scale_late_steps_and_decay():
    lam = np.array([[0.5, 2.0, 8.0, 100.0]])
    w = executed_weights(lam, execute=2, late_weight=0.5, scale=0.1)
    np.testing.assert_allclose(w, [[np.log(6.0), np.log(21.0), np.log(81.0), 0.5 * np.log(1001.0)]])
    # a lost object weighs a few times a tracked one, not thousands
    assert w[0, 2] / w[0, 0] < 3
    # decay: step k of p weighs 1 - d·k/(p - 1) more
    d = executed_weights(lam, execute=3, late_weight=1.0, scale=0.1, decay=0.6)
    np.testing.assert_allclose(d, np.log1p(lam / 0.1) * [1.0, 0.8, 0.6, 0.4])


def test_search_points_cover_the_principal_axes_and_share_the_weight():
    rig = one_camera_above_origin()
    n, p = 3, 6
    pos = np.zeros((n, p, 3))
    pos[:, :, 1] = 50.0
    pos[:, :, 0] = [[-20.0], [0.0], [20.0]]
    cov = np.tile(1e-4 * np.eye(3), (n, p, 1, 1))
    # object 1 is lost: σ = 8 along a tilted axis, growing over the steps
    axis = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    grow = np.linspace(1.0, 2.0, p)
    cov[1] += (64.0 * grow)[:, None, None] * np.outer(axis, axis)
    lam = np.linalg.eigvalsh(cov)[..., -1]
    t = search_targets(rig, pos, cov, lam, execute=4, spread=1.5, threshold=0.5, max_searched=4)
    np.testing.assert_array_equal(t.searched, [1])
    np.testing.assert_array_equal(t.objects, [0, 1, 2, 1, 1, 1, 1, 1, 1])
    assert t.positions.shape == (9, p, 3)
    np.testing.assert_array_equal(t.positions[:3], pos)
    # each object's shares sum to one; the mean keeps the largest
    np.testing.assert_allclose(np.bincount(t.objects, weights=t.share), 1.0)
    assert t.share[1] > t.share[3]
    # the point pair along the lost axis sits at ±1.5 σ(k) from the mean at every step
    offsets = t.positions[3:] - pos[1][None]
    along = np.abs(offsets @ axis)
    largest = along.max(axis=0)
    np.testing.assert_allclose(largest, 1.5 * np.sqrt(64.0 * grow + 1e-4), rtol=1e-9)
    # the other points stay within 1.5 σ of the tiny axes
    assert np.sum(along > 1.0, axis=0).tolist() == [2] * p


def test_at_most_max_searched_objects_are_searched_most_uncertain_first():
    rig = one_camera_above_origin()
    n, p = 4, 3
    pos = np.zeros((n, p, 3))
    pos[:, :, 1] = 50.0
    cov = np.tile(np.eye(3), (n, p, 1, 1)) * np.array([100.0, 400.0, 1e-4, 900.0])[:, None, None, None]
    lam = np.linalg.eigvalsh(cov)[..., -1]
    t = search_targets(rig, pos, cov, lam, execute=2, spread=1.0, threshold=0.5, max_searched=2)
    np.testing.assert_array_equal(t.searched, [3, 1])
    assert t.positions.shape[0] == n + 12
    none = search_targets(rig, pos, cov, lam, execute=2, spread=0.0, threshold=0.5, max_searched=2)
    assert none.positions.shape[0] == n and none.searched.size == 0


def test_cycle_inputs_split_a_searched_objects_weight():
    rig = paper_rig(2)
    pol = ImprovedPolicy(
        late_weight=1.0, max_searched=4, weight_decay=0.0, near_distance=0.0, search_boost=1.0
    )  # the split alone, no boost
    n, p = 2, 8
    q = p
    pos = np.zeros((n, q, 3))
    pos[:, :, 1] = 40.0
    pos[1, :, 0] = 10.0
    cov = np.tile(1e-4 * np.eye(3), (n, q, 1, 1))
    cov[0] *= np.linspace(1.0, 5.0, q)[:, None, None] * 1e6  # lost, growing
    lam = np.linalg.eigvalsh(cov)[..., -1]
    inp = cycle_inputs("improved", rig, pos, cov, lam, execute=4, policy=pol, backend="numpy")
    t = inp["targets"]
    assert inp["objects"].shape == (n + 6, p, 3)
    assert inp["look_margin"].shape == (2, n + 6, p, 2)
    assert np.all(inp["look_margin"][:, [0, 2, 3, 4, 5, 6, 7]] == 0)  # the searched object's targets
    # a look weighs log(1 + λ / scale), and a searched object's targets add up to its own weight
    own = executed_weights(lam, 4, 1.0, pol.weight_scale)
    np.testing.assert_allclose(inp["weights"][1], own[1])
    np.testing.assert_allclose(inp["weights"][t.objects == 0].sum(axis=0), own[0])


def _two_lost_and_one_tracked(pol):
    """cycle_inputs for three objects, 0 and 2 lost (λ_max now 1e2 and 1e4), 1 tracked."""
    rig = paper_rig(2)
    n, p = 3, 8
    pos = np.zeros((n, p, 3))
    pos[:, :, 1] = 40.0
    pos[1, :, 0] = 10.0
    pos[2, :, 2] = -10.0
    cov = np.tile(1e-4 * np.eye(3), (n, p, 1, 1))
    cov[0] = np.diag([1e2, 30.0, 10.0])  # lost, anisotropic: the axes' points get unequal shares
    cov[2] = np.diag([1e4, 1e3, 3e3])
    lam = np.linalg.eigvalsh(cov)[..., -1]
    return cycle_inputs("improved", rig, pos, cov, lam, execute=4, policy=pol, backend="numpy"), lam


def test_a_cycle_that_searches_one_object_boosts_its_targets():
    base = dict(weight_decay=0.0, late_weight=1.0, near_distance=0.0)
    assert ImprovedPolicy().search_boost == 3.0  # the default
    plain, lam = _two_lost_and_one_tracked(ImprovedPolicy(**base, max_searched=2, search_boost=1.0))
    t = plain["targets"]
    assert sorted(t.searched.tolist()) == [0, 2]
    own = executed_weights(lam, 4, 1.0, 0.1)
    for j in (0, 2):  # a searched object's targets add up to its weight
        np.testing.assert_allclose(plain["weights"][t.objects == j].sum(axis=0), own[j])
    # two objects searched: nobody weighs more
    both, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, max_searched=2, search_boost=3.0))
    np.testing.assert_array_equal(both["weights"], plain["weights"])
    # one searched object (the most uncertain, 2): its targets weigh three times their share, the rest as before
    one_plain, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, max_searched=1, search_boost=1.0))
    one, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, max_searched=1, search_boost=3.0))
    t1 = one["targets"]
    assert t1.searched.tolist() == [2]
    mine = t1.objects == 2
    share = t1.share[mine]
    assert share.max() < 0.5  # the weight really was split
    np.testing.assert_allclose(one["weights"][mine], 3.0 * one_plain["weights"][mine])
    np.testing.assert_allclose(one["weights"][mine].sum(axis=0), 3.0 * own[2])
    np.testing.assert_array_equal(one["weights"][~mine], one_plain["weights"][~mine])


def test_boost_searched_rejects_bad_arguments_by_name():
    inp, lam = _two_lost_and_one_tracked(ImprovedPolicy())
    t, w = inp["targets"], inp["weights"]
    np.testing.assert_array_equal(boost_searched(w, t, 1.0), w)
    with pytest.raises(ValueError, match="weights: expected"):
        boost_searched(w[:-1], t, 3.0)
    for value in (0.0, np.inf, -1.0):
        with pytest.raises(ValueError, match="search_boost: must"):
            ImprovedPolicy(search_boost=value)


def _near_nadir_case(p=30):
    """One camera above the origin; object 0 1.5 m beside its nadir (σ = 0.5 m: azimuth σ 0.33 rad,
    2.5 half views), object 1 40 m out (azimuth σ 0.01 rad), object 2 lost (σ = 1e4 m)."""
    rig = one_camera_above_origin()
    pos = np.tile(np.array([[1.5, 60.0, 0.0], [40.0, 70.0, 0.0], [0.0, 50.0, 5.0]])[:, None, :], (1, p, 1))
    lam = np.tile(np.array([0.25, 0.25, 1e8])[:, None], (1, p))
    cov = lam[..., None, None] * np.eye(3)
    return rig, pos, cov, lam


def test_objects_nearer_than_near_distance_weigh_as_their_angular_uncertainty():
    near = 50.0
    rig, pos, cov, lam = _near_nadir_case()  # (the search boost off: the weights here are the near factor's)
    # from the camera at (0, 100, 0): horizontal distances 1.5, 40, 5 m
    delta = pos[:, 0] - rig.positions[0]
    dist = np.hypot(delta[:, 0], delta[:, 2])
    assert np.allclose(dist[1], 40.0)
    base = cycle_inputs(
        "improved", rig, pos, cov, lam, 15, ImprovedPolicy(near_distance=0.0, search_boost=1.0), backend="numpy"
    )
    on = ImprovedPolicy(near_distance=near, search_boost=1.0)
    weighed = cycle_inputs("improved", rig, pos, cov, lam, 15, on, backend="numpy")
    np.testing.assert_array_equal(weighed["objects"], base["objects"])
    np.testing.assert_array_equal(weighed["look_margin"], base["look_margin"])  # only the weights change
    pol = ImprovedPolicy(near_distance=0.0, search_boost=1.0)
    objects = base["targets"].objects
    for j in range(3):
        # every target of object j (its mean, sweep and search points) weighs as if λ were (D / d)² λ
        expected = executed_weights(
            lam[j : j + 1] * (near / dist[j]) ** 2, 15, pol.late_weight, pol.weight_scale, pol.weight_decay
        )[0]
        share = base["targets"].share[objects == j]
        np.testing.assert_allclose(
            weighed["weights"][objects == j], np.maximum(share[:, None] * expected, 1e-12), rtol=1e-12
        )
        assert (weighed["weights"][objects == j] > base["weights"][objects == j]).all()
    # objects beyond near_distance keep their weights; 0 turns it off
    beyond = 0.9 * dist.min()
    far_policy = ImprovedPolicy(near_distance=beyond, search_boost=1.0)
    far = cycle_inputs("improved", rig, pos, cov, lam, 15, far_policy, backend="numpy")
    np.testing.assert_array_equal(far["weights"], base["weights"])
    np.testing.assert_allclose(near_factor(rig, pos, beyond), 1.0)
    np.testing.assert_allclose(near_factor(rig, pos, near)[1], (near / dist[1]) ** 2)
    for bad in (-1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="near_distance"):
            ImprovedPolicy(near_distance=bad)
        with pytest.raises(ValueError, match="near_distance"):
            near_factor(rig, pos, bad)


def test_near_objects_are_measured_horizontally_from_the_camera_that_sees_their_azimuth_best():
    assert ImprovedPolicy().near_distance == 50.0  # the default
    # two cameras 30 m apart; an object right under camera 0, 30 m beside camera 1's axis
    rig = cc.CameraRig(
        [[0.0, 100.0, 0.0], [30.0, 100.0, 0.0]],
        [[-np.pi / 2, 0.0]] * 2,
        (np.pi / 12, np.pi / 12),
        5 * np.pi,
        10.0,
        100.0,
    )
    pos = np.array([[[0.0, 20.0, 0.0]]])
    np.testing.assert_allclose(near_factor(rig, pos, 50.0), (50.0 / 30.0) ** 2)


def test_sweep_points_turn_the_mean_about_the_cameras_vertical_axis():
    rig, pos, cov, lam = _near_nadir_case()
    searched = search_targets(rig, pos, cov, lam, 15, 1.5, 0.5, 4)
    assert searched.searched.tolist() == [2]
    t = sweep_targets(rig, searched, lam, 15, step=0.15, points=2, threshold=0.5)
    assert t.swept.tolist() == [0]  # not the well-placed one, not the searched one
    assert t.searched.tolist() == [2]
    extra = slice(searched.positions.shape[0], None)
    assert t.objects[extra].tolist() == [0] * 4
    np.testing.assert_array_equal(t.positions[: searched.positions.shape[0]], searched.positions)
    ang = local_angles(rig, t.positions, backend="numpy")[0]  # (targets, p, 2)
    dist = np.linalg.norm(t.positions - rig.positions[0], axis=-1)
    for point, offset in zip(t.positions[extra], [0.15, 0.3, -0.15, -0.3]):
        k = np.flatnonzero((t.positions == point).all(axis=(1, 2)))[0]
        np.testing.assert_allclose(ang[k, :, 0], ang[0, :, 0], atol=1e-12)  # same elevation
        np.testing.assert_allclose(ang[k, :, 1] - ang[0, :, 1], offset, atol=1e-12)  # azimuth turned
        np.testing.assert_allclose(dist[k], dist[0], rtol=1e-12)
    # shares: the Gaussian density at each azimuth offset, σ = 0.5 / 1.5, summing to 1 with the mean
    q = np.exp(-0.5 * (np.array([0.15, 0.3, 0.15, 0.3]) / (0.5 / 1.5)) ** 2)
    np.testing.assert_allclose(t.share[extra], q / (1 + q.sum()))
    assert t.share[0] == pytest.approx(1 / (1 + q.sum()))
    assert t.share[1] == 1.0
    # off, or above the threshold: nothing added
    assert sweep_targets(rig, searched, lam, 15, step=0.0, points=2, threshold=0.5) is searched
    assert sweep_targets(rig, searched, lam, 15, step=0.15, points=2, threshold=3.0) is searched
    for kwargs, needle in [
        (dict(step=np.nan), "step"),
        (dict(step=-0.1), "step"),
        (dict(points=0), "points"),
        (dict(threshold=0.0), "threshold"),
    ]:
        with pytest.raises(ValueError, match=needle):
            sweep_targets(rig, searched, lam, 15, **{**dict(step=0.15, points=2, threshold=0.5), **kwargs})
    with pytest.raises(ValueError, match="lam"):
        sweep_targets(rig, searched, lam[:, :5], 15, step=0.15, points=2, threshold=0.5)


def test_search_targets_rejects_bad_arguments_by_name():
    rig, pos, cov, lam = _near_nadir_case()
    good = dict(spread=1.5, threshold=0.5, max_searched=4)
    assert search_targets(rig, pos, cov, lam, 15, **good).searched.tolist() == [2]
    # zero spread or zero objects searched: off, the plain targets
    for off in (dict(spread=0.0), dict(max_searched=0)):
        t = search_targets(rig, pos, cov, lam, 15, **{**good, **off})
        assert t.searched.size == 0 and t.positions.shape == pos.shape
    for kwargs, needle in [
        (dict(spread=-1.0), "spread"),
        (dict(spread=np.inf), "spread"),
        (dict(threshold=0.0), "threshold"),
        (dict(threshold=np.nan), "threshold"),
        (dict(max_searched=-1), "max_searched"),
        (dict(max_searched=2.5), "max_searched"),
    ]:
        with pytest.raises(ValueError, match=needle):
            search_targets(rig, pos, cov, lam, 15, **{**good, **kwargs})
    for args, needle in [
        ((pos, cov, lam[:, :5]), "lam"),
        ((pos, cov[:2], lam), "pos_cov"),
        ((pos[..., :2], cov, lam), "positions"),
    ]:
        with pytest.raises(ValueError, match=needle):
            search_targets(rig, *args, 15, **good)


def test_a_plan_with_sweep_points_covers_more_of_the_azimuth_uncertainty():
    # the near-nadir object alone, at rest; the chance its true position (sampled from its
    # Gaussian) is in view at some executed step, for the optimal plan with and without sweeps
    rig, pos, cov, lam = _near_nadir_case()
    pos, cov, lam = pos[:1], cov[:1], lam[:1]
    state = cc.CameraState(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))
    samples = pos[0, 0] + 0.5 * np.random.default_rng(0).standard_normal((4000, 3))
    coverage = {}
    for step in (0.15, 0.0):
        inputs = cycle_inputs(
            "improved", rig, pos, cov, lam, 15, ImprovedPolicy(sweep_step=step, weight_decay=0.0), backend="numpy"
        )
        assert inputs.pop("targets").swept.size == (1 if step else 0)
        objects = inputs.pop("objects")
        plan = cc.plan(rig, state, objects, inputs.pop("weights"), DT, time_limit=5.0, **inputs)
        assert plan.status == "optimal"
        assert_plan_valid(plan, rig, state, objects, DT)
        seen = in_view(rig, plan.angles, np.repeat(samples[:, None, :], pos.shape[1], axis=1))[0]
        coverage[step] = seen[:, 1:16].any(axis=1).mean()
    # a look at the mean covers ±half a view of an azimuth σ of 2.5 half views (~30 %); the sweep
    # across five points 0.15 rad apart covers about ±2σ
    assert coverage[0.0] < 0.4 and coverage[0.15] > 0.8


def test_improved_policy_rejects_bad_values():
    for change, needle in [
        (dict(weight_scale=0.0), "weight_scale: must be > 0"),
        (dict(late_weight=1.5), "late_weight: must be <= 1"),
        (dict(margin_sigmas=-1.0), "margin_sigmas"),
        (dict(near_distance=np.nan), "near_distance"),
        (dict(search_threshold=0.0), "search_threshold"),
        (dict(max_searched=-1), "max_searched"),
        (dict(max_searched=2.0), "max_searched: expected an integer"),
        (dict(weight_decay=1.0), "weight_decay: must be < 1"),
        (dict(execute=0), "execute"),
        (dict(sweep_step=-0.1), "sweep_step"),
        (dict(sweep_step=np.nan), "sweep_step"),
        (dict(late_weight="high"), "late_weight: expected a number"),
        (dict(lookahead=3), "lookahead: unknown key"),
    ]:
        with pytest.raises(ValueError, match=needle):
            ImprovedPolicy(**change)


def test_lost_objects_are_searched_and_every_cycle_is_valid():
    """Closed loop with objects whose filters start very uncertain: the search points are in the
    model from the first cycle, and every plan still meets the kinematics."""
    from camcoord_rs.scenario import Scenario
    from camcoord_rs.sim import PaperWorld

    sc = Scenario(run={"steps": 45}, planner={"mode": "improved"}, improved={"max_searched": 4})
    world = PaperWorld(sc, 5, seed=2)
    bank = cc.KalmanBank(world.states, np.tile(400.0 * np.eye(9), (5, 1, 1)), sc.run.dt)
    ctrl = cc.RecedingHorizon(
        world.rig, bank, sc.run.dt, sc.run.horizon, sc.run.execute, time_limit=0.5, mode="improved", policy=sc.improved
    )
    searched = 0
    for _ in range(sc.run.steps):
        if ctrl.replan_due:
            start = ctrl.state
            plan = ctrl.replan()
            targets = ctrl.last_problem[1]
            assert_plan_valid(plan, world.rig, start, targets, sc.run.dt)
            searched += ctrl.last_targets.searched.size
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
    assert searched > 0
