"""The improved mode's pieces (camcoord_rs.policy), each pinned against hand-computed values."""

from dataclasses import replace

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs.policy import (ImprovedPolicy, _erf, angular_margin, cycle_inputs, executed_weights, forecast_steps,
                                hit_probability, near_factor, search_targets, searched_weights, sweep_targets)
from camcoord_rs.geometry import in_view, local_angles
from checks import assert_plan_valid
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


def test_executed_weights_curves_cap_and_late_steps():
    lam = np.array([[0.5, 2.0, 8.0, 100.0]])
    w = executed_weights(lam, execute=2, late_weight=0.1, cap=4.0, curve="linear")
    np.testing.assert_allclose(w, [[0.5, 2.0, 4.0, 0.4]])
    w = executed_weights(lam, execute=2, late_weight=0.5, curve="log", scale=0.1)
    np.testing.assert_allclose(w, [[np.log(6.0), np.log(21.0), np.log(81.0), 0.5 * np.log(1001.0)]])
    # a lost object weighs a few times a tracked one, not thousands
    assert w[0, 2] / w[0, 0] < 3
    with pytest.raises(ValueError, match="curve"):
        executed_weights(lam, 2, 0.5, curve="cubic")
    # decay: step k of p weighs 1 - d·k/(p - 1) more
    d = executed_weights(lam, execute=3, late_weight=1.0, curve="linear", decay=0.6)
    np.testing.assert_allclose(d, lam * [1.0, 0.8, 0.6, 0.4])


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


def test_cycle_inputs_split_a_searched_objects_weight_and_weigh_by_the_lookahead():
    rig = paper_rig(2)
    pol = ImprovedPolicy(lookahead=5, weight_cap=np.inf, late_weight=1.0, weight_curve="linear", max_searched=4,
                         weight_decay=0.0, near_distance=0.0, search_boost=1.0)  # the split alone, no boost
    n, p = 2, 8
    q = forecast_steps("improved", p, pol)
    assert q == 13 and forecast_steps("paper", p, pol) == p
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
    # the weights come from λ five steps later, and a searched object's add up to its own
    np.testing.assert_allclose(inp["weights"][1], lam[1, 5:])
    np.testing.assert_allclose(inp["weights"][t.objects == 0].sum(axis=0), lam[0, 5:])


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


def test_searched_objects_can_pay_from_their_likeliest_target_and_weigh_more():
    base = dict(weight_curve="linear", weight_decay=0.0, late_weight=1.0, near_distance=0.0, max_searched=2,
                search_belief="gaussian", search_boost=1.0, search_boost_guard="none")
    plain, lam = _two_lost_and_one_tracked(ImprovedPolicy(**base))
    t = plain["targets"]
    assert sorted(t.searched.tolist()) == [0, 2]
    for j in (0, 2):  # as shipped: a searched object's targets add up to its weight
        np.testing.assert_allclose(plain["weights"][t.objects == j].sum(axis=0), lam[j])
    # "top": each target's share over the largest of its object's, times the boost; the tracked
    # object untouched; past search_boost_max_lambda (object 2, λ 1e4) nothing changes
    pol = ImprovedPolicy(**{**base, "search_boost": 3.0}, search_share="top", search_boost_max_lambda=1e3)
    inp, _ = _two_lost_and_one_tracked(pol)
    np.testing.assert_array_equal(inp["objects"], plain["objects"])
    mine = t.objects == 0
    share = t.share[mine]
    assert share.max() < 0.5  # the weight really was split
    np.testing.assert_allclose(inp["weights"][mine], 3.0 * lam[0] * (share / share.max())[:, None])
    np.testing.assert_allclose(inp["weights"][mine].max(axis=0), 3.0 * lam[0])  # the likeliest pays it all, ×3
    np.testing.assert_array_equal(inp["weights"][~mine], plain["weights"][~mine])
    # the boost alone keeps the split: the targets add up to three times the weight
    inp, _ = _two_lost_and_one_tracked(ImprovedPolicy(**{**base, "search_boost": 3.0}))
    for j in (0, 2):
        np.testing.assert_allclose(inp["weights"][t.objects == j].sum(axis=0), 3.0 * lam[j])
    np.testing.assert_array_equal(inp["weights"][t.objects == 1], plain["weights"][t.objects == 1])


def test_the_boost_guard_limits_which_searched_objects_weigh_more():
    base = dict(weight_curve="linear", weight_decay=0.0, late_weight=1.0, near_distance=0.0, max_searched=2,
                search_belief="gaussian", search_boost=3.0)
    assert (ImprovedPolicy().search_boost, ImprovedPolicy().search_boost_guard) == (3.0, "alone")  # the defaults
    plain, lam = _two_lost_and_one_tracked(ImprovedPolicy(**{**base, "search_boost": 1.0}))
    every, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, search_boost_guard="none"))
    t = plain["targets"]
    assert sorted(t.searched.tolist()) == [0, 2] and lam[0, 0] < lam[2, 0]
    # "likeliest": object 0 (λ_max 1e2) weighs three times more, object 2 (1e4) as without the boost
    inp, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, search_boost_guard="likeliest"))
    np.testing.assert_allclose(inp["weights"][t.objects == 0], every["weights"][t.objects == 0])
    np.testing.assert_array_equal(inp["weights"][t.objects != 0], plain["weights"][t.objects != 0])
    # "alone": two objects searched, so nobody weighs more ...
    inp, _ = _two_lost_and_one_tracked(ImprovedPolicy(**base, search_boost_guard="alone"))
    np.testing.assert_array_equal(inp["weights"], plain["weights"])
    # ... and with one searched object it boosts as "none" does
    one = ImprovedPolicy(**{**base, "max_searched": 1}, search_boost_guard="none")
    for guard in ("alone", "likeliest"):
        inp, _ = _two_lost_and_one_tracked(replace(one, search_boost_guard=guard))
        ref, _ = _two_lost_and_one_tracked(one)
        assert inp["targets"].searched.tolist() == [2]
        np.testing.assert_array_equal(inp["weights"], ref["weights"])
    assert not np.array_equal(ref["weights"], _two_lost_and_one_tracked(replace(one, search_boost=1.0))[0]["weights"])
    # with the λ limit, "likeliest" picks among the objects under it
    capped = ImprovedPolicy(**base, search_boost_guard="likeliest", search_boost_max_lambda=50.0)
    inp, _ = _two_lost_and_one_tracked(capped)
    np.testing.assert_array_equal(inp["weights"], plain["weights"])


def test_searched_weights_rejects_bad_arguments_by_name():
    inp, lam = _two_lost_and_one_tracked(ImprovedPolicy(search_belief="gaussian"))
    t, w = inp["targets"], inp["weights"]
    np.testing.assert_array_equal(searched_weights(w, t, lam[:, 0]), w)  # the defaults change nothing
    with pytest.raises(ValueError, match="share: must be one of"):
        searched_weights(w, t, lam[:, 0], share="best")
    with pytest.raises(ValueError, match="weights: expected"):
        searched_weights(w[:-1], t, lam[:, 0])
    with pytest.raises(ValueError, match="lam_now: contains NaN"):
        searched_weights(w, t, np.full(3, np.nan))
    with pytest.raises(ValueError, match="guard: must be one of"):
        searched_weights(w, t, lam[:, 0], guard="first")
    with pytest.raises(ValueError, match=r"lam_now: expected one value per object \(3 or more\), got 2"):
        searched_weights(w, t, lam[:2, 0])
    for kwargs, needle in [(dict(search_share="best"), "search_share: must be one of"),
                           (dict(search_boost=0.0), "search_boost: must be finite and > 0"),
                           (dict(search_boost=np.inf), "search_boost: must be finite and > 0"),
                           (dict(search_boost_max_lambda=0.0), "search_boost_max_lambda: must be > 0"),
                           (dict(search_boost_guard="all"), "search_boost_guard: must be one of")]:
        with pytest.raises(ValueError, match=needle):
            ImprovedPolicy(**kwargs)


def test_erf_matches_the_standard_library():
    import math

    x = np.linspace(-6.0, 6.0, 2001)
    np.testing.assert_allclose(_erf(x), [math.erf(v) for v in x], atol=2e-7)


@pytest.mark.parametrize("sigma", [0.2, 0.8, 2.0, 5.0])
def test_hit_probability_matches_sampled_positions(sigma):
    """Independent check: sample positions around the mean, take their local angles and the
    box test of a look centred on the mean; the share that stays in view is P (the linearised
    angular deviations are good while σ is small against the distance)."""
    rig = one_camera_above_origin()
    mean = np.array([30.0, 60.0, 10.0])
    rng = np.random.default_rng(1)
    samples = mean + sigma * rng.standard_normal((40000, 3))
    ang = cc.local_angles(rig, samples[:, None, :], backend="numpy")[0, :, 0]
    centre = cc.local_angles(rig, mean[None, None, :], backend="numpy")[0, 0, 0]
    inside = np.all(np.abs(ang - centre) <= 0.5 * rig.fov[0], axis=-1).mean()
    p = hit_probability(rig, mean[None, None, :], np.array([[sigma ** 2]]))
    assert p.shape == (1, 1)
    assert p[0, 0] == pytest.approx(inside, abs=0.02)


def test_angular_helpers_reject_bad_shapes_by_name():
    rig = one_camera_above_origin()
    with pytest.raises(ValueError, match=r"lam: expected shape \(3, 5\)"):
        hit_probability(rig, np.zeros((3, 5, 3)), np.zeros((3, 4)))
    with pytest.raises(ValueError, match="positions: expected shape"):
        angular_margin(rig, np.zeros((3, 5)), np.zeros((3, 5)), 1.0, 0.6)
    with pytest.raises(ValueError, match="lam: contains NaN"):
        hit_probability(rig, np.zeros((1, 1, 3)), np.array([[np.nan]]))


def test_hit_power_weighs_by_the_best_cameras_odds_and_spares_searched_objects():
    rig = paper_rig(2)
    n, p = 3, 6
    pos = np.zeros((n, p, 3))
    pos[:, :, 1] = 40.0
    pos[1, :, 0], pos[2, :, 2] = 10.0, -5.0
    cov = np.tile(np.eye(3), (n, p, 1, 1)) * np.array([1e-4, 4.0, 1e8])[:, None, None, None]  # sure, unsure, lost
    lam = np.linalg.eigvalsh(cov)[..., -1]
    # no sweeps: the unsure object would be swept, and its sweep points would share its weight
    base = cycle_inputs("improved", rig, pos, cov, lam, 3, ImprovedPolicy(sweep_step=0.0, max_searched=4), backend="numpy")
    odds = cycle_inputs("improved", rig, pos, cov, lam, 3, ImprovedPolicy(hit_power=2.0, sweep_step=0.0,
                                                                                       max_searched=4), backend="numpy")
    assert base["targets"].searched.tolist() == [2]
    P = hit_probability(rig, pos, lam)
    assert P[0].min() > 0.999 and 0.05 < P[1].max() < 0.95
    np.testing.assert_allclose(odds["weights"][:2], base["weights"][:2] * P[:2] ** 2)
    np.testing.assert_array_equal(odds["weights"][2:], base["weights"][2:])  # the lost one and its points


def _near_nadir_case(p=30):
    """One camera above the origin; object 0 1.5 m beside its nadir (σ = 0.5 m: azimuth σ 0.33 rad,
    2.5 half views), object 1 40 m out (azimuth σ 0.01 rad), object 2 lost (σ = 1e4 m)."""
    rig = one_camera_above_origin()
    pos = np.tile(np.array([[1.5, 60.0, 0.0], [40.0, 70.0, 0.0], [0.0, 50.0, 5.0]])[:, None, :], (1, p, 1))
    lam = np.tile(np.array([0.25, 0.25, 1e8])[:, None], (1, p))
    cov = lam[..., None, None] * np.eye(3)
    return rig, pos, cov, lam


def test_unobserved_objects_weigh_unobserved_boost_times_more_on_every_target():
    rig, pos, cov, lam = _near_nadir_case()
    pol = ImprovedPolicy(unobserved_boost=3.0)
    base = cycle_inputs("improved", rig, pos, cov, lam, 15, pol, backend="numpy")
    young = np.array([True, False, False])
    boosted = cycle_inputs("improved", rig, pos, cov, lam, 15, pol, backend="numpy", unobserved=young)
    objects = base["targets"].objects
    assert (objects == 0).sum() > 1  # object 0 is swept: its mean and its sweep points
    np.testing.assert_allclose(boosted["weights"][objects == 0], 3.0 * base["weights"][objects == 0])
    np.testing.assert_array_equal(boosted["weights"][objects != 0], base["weights"][objects != 0])
    np.testing.assert_array_equal(boosted["objects"], base["objects"])
    off = cycle_inputs("improved", rig, pos, cov, lam, 15, ImprovedPolicy(unobserved_boost=1.0), backend="numpy",
                       unobserved=young)
    np.testing.assert_array_equal(off["weights"], base["weights"])
    # the paper mode ignores it
    paper = cycle_inputs("paper", rig, pos, cov, lam, 15, pol, backend="numpy", unobserved=young)
    np.testing.assert_array_equal(paper["weights"], cycle_inputs("paper", rig, pos, cov, lam, 15, pol,
                                                                 backend="numpy")["weights"])
    with pytest.raises(ValueError, match="unobserved"):
        cycle_inputs("improved", rig, pos, cov, lam, 15, pol, backend="numpy", unobserved=young[:2])
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="unobserved_boost"):
            ImprovedPolicy(unobserved_boost=bad)


@pytest.mark.parametrize("measure, near", [("distance", 100.0), ("horizontal", 50.0)])
def test_objects_nearer_than_near_distance_weigh_as_their_angular_uncertainty(measure, near):
    rig, pos, cov, lam = _near_nadir_case()  # (the search boost off: the weights here are the near factor's)
    # from the camera at (0, 100, 0): distances ~40 m, 50 m, ~50 m; horizontal distances 1.5, 40, 5 m
    delta = pos[:, 0] - rig.positions[0]
    dist = np.linalg.norm(delta, axis=-1) if measure == "distance" else np.hypot(delta[:, 0], delta[:, 2])
    assert np.allclose(dist[1], 50.0 if measure == "distance" else 40.0)
    base = cycle_inputs("improved", rig, pos, cov, lam, 15, ImprovedPolicy(near_distance=0.0, search_boost=1.0),
                        backend="numpy")
    on = ImprovedPolicy(near_distance=near, near_measure=measure, search_boost=1.0)
    weighed = cycle_inputs("improved", rig, pos, cov, lam, 15, on, backend="numpy")
    np.testing.assert_array_equal(weighed["objects"], base["objects"])
    np.testing.assert_array_equal(weighed["look_margin"], base["look_margin"])  # only the weights change
    pol = ImprovedPolicy(near_distance=0.0, search_boost=1.0)
    objects = base["targets"].objects
    for j in range(3):
        # every target of object j (its mean, sweep and search points) weighs as if λ were (D / d)² λ
        expected = executed_weights(lam[j:j + 1] * (near / dist[j]) ** 2, 15, pol.late_weight, pol.weight_cap,
                                    pol.weight_curve, pol.weight_scale, pol.weight_decay)[0]
        share = base["targets"].share[objects == j]
        np.testing.assert_allclose(weighed["weights"][objects == j], np.maximum(share[:, None] * expected, 1e-12),
                                   rtol=1e-12)
        assert (weighed["weights"][objects == j] > base["weights"][objects == j]).all()
    # objects beyond near_distance keep their weights; 0 turns it off
    beyond = 0.9 * dist.min()
    far_policy = ImprovedPolicy(near_distance=beyond, near_measure=measure, search_boost=1.0)
    far = cycle_inputs("improved", rig, pos, cov, lam, 15, far_policy, backend="numpy")
    np.testing.assert_array_equal(far["weights"], base["weights"])
    np.testing.assert_allclose(near_factor(rig, pos, beyond, measure=measure), 1.0)
    np.testing.assert_allclose(near_factor(rig, pos, near, measure=measure)[1], (near / dist[1]) ** 2)
    for bad in (-1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="near_distance"):
            ImprovedPolicy(near_distance=bad)
        with pytest.raises(ValueError, match="near_distance"):
            near_factor(rig, pos, bad)


def test_near_objects_are_measured_horizontally_from_the_camera_that_sees_their_azimuth_best():
    assert (ImprovedPolicy().near_distance, ImprovedPolicy().near_measure) == (50.0, "horizontal")  # the defaults
    # two cameras 30 m apart; an object right under camera 0, 30 m beside camera 1's axis
    rig = cc.CameraRig([[0.0, 100.0, 0.0], [30.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]] * 2, (np.pi / 12, np.pi / 12),
                       5 * np.pi, 10.0, 100.0)
    pos = np.array([[[0.0, 20.0, 0.0]]])
    np.testing.assert_allclose(near_factor(rig, pos, 50.0, measure="horizontal"), (50.0 / 30.0) ** 2)
    np.testing.assert_array_equal(near_factor(rig, pos, 50.0), near_factor(rig, pos, 50.0, measure="horizontal"))
    np.testing.assert_allclose(near_factor(rig, pos, 100.0, measure="distance"), (100.0 / 80.0) ** 2)
    with pytest.raises(ValueError, match="near_measure"):
        ImprovedPolicy(near_measure="vertical")
    with pytest.raises(ValueError, match="measure"):
        near_factor(rig, pos, 50.0, measure="vertical")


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
    for kwargs, needle in [(dict(step=np.nan), "step"), (dict(step=-0.1), "step"), (dict(points=0), "points"),
                           (dict(threshold=0.0), "threshold")]:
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
    for kwargs, needle in [(dict(spread=-1.0), "spread"), (dict(spread=np.inf), "spread"),
                           (dict(threshold=0.0), "threshold"), (dict(threshold=np.nan), "threshold"),
                           (dict(max_searched=-1), "max_searched"), (dict(max_searched=2.5), "max_searched")]:
        with pytest.raises(ValueError, match=needle):
            search_targets(rig, pos, cov, lam, 15, **{**good, **kwargs})
    for args, needle in [((pos, cov, lam[:, :5]), "lam"), ((pos, cov[:2], lam), "pos_cov"),
                         ((pos[..., :2], cov, lam), "positions")]:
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
        inputs = cycle_inputs("improved", rig, pos, cov, lam, 15, ImprovedPolicy(sweep_step=step, weight_decay=0.0),
                              backend="numpy")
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
    for change, needle in [(dict(weight_cap=0.0), "weight_cap"), (dict(weight_curve="cubic"), "weight_curve"),
                           (dict(weight_scale=0.0), "weight_scale"),
                           (dict(lookahead=-1), "lookahead"), (dict(search_spread=-1.0), "search_spread"),
                           (dict(search_threshold=0.0), "search_threshold"), (dict(max_searched=-1), "max_searched"),
                           (dict(min_margin_fraction=0.7), "min_margin_fraction"), (dict(weight_decay=1.0), "weight_decay"),
                           (dict(hit_power=-0.5), "hit_power"), (dict(hit_power=np.inf), "hit_power"),
                           (dict(sweep_step=-0.1), "sweep_step"), (dict(sweep_step=np.nan), "sweep_step"),
                           (dict(sweep_points=0), "sweep_points"), (dict(sweep_threshold=0.0), "sweep_threshold")]:
        with pytest.raises(ValueError, match=needle):
            ImprovedPolicy(**change)


def test_lost_objects_are_searched_and_every_cycle_is_valid():
    """Closed loop with objects whose filters start very uncertain: the search points are in the
    model from the first cycle, and every plan still meets the kinematics."""
    from camcoord_rs.scenario import Scenario
    from camcoord_rs.sim import PaperWorld

    sc = Scenario(steps=45, mode="improved", policy=ImprovedPolicy(max_searched=4))
    world = PaperWorld(sc, 5, seed=2)
    bank = cc.KalmanBank(world.states, np.tile(400.0 * np.eye(9), (5, 1, 1)), sc.dt)
    ctrl = cc.RecedingHorizon(world.rig, bank, sc.dt, sc.horizon, sc.execute, time_limit=0.5, mode="improved",
                              policy=sc.policy)
    searched = 0
    for _ in range(sc.steps):
        if ctrl.replan_due:
            start = ctrl.state
            plan = ctrl.replan()
            targets = ctrl.last_problem[1]
            assert_plan_valid(plan, world.rig, start, targets, sc.dt)
            searched += ctrl.last_targets.searched.size
        command = ctrl.next_command()
        world.step()
        ctrl.predict()
        _, seen, z = world.observe(command.angles)
        ctrl.update(seen, z)
    assert searched > 0
