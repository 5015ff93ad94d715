"""Particle beliefs of lost objects (camcoord_rs.belief): the cloud follows the filters' own
motion model, learns from empty looks, and the improved mode searches on its clusters."""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs.belief import LostBeliefs
from camcoord_rs.geometry import in_view, local_angles
from camcoord_rs.options import ImprovedPolicy
from camcoord_rs.policy import cycle_inputs
from camcoord_rs.targets import SearchTargets, belief_search_targets, search_targets

DT = 0.02
POSITION = [0, 3, 6]


def one_camera_above_origin():
    return cc.CameraRig([[0.0, 100.0, 0.0]], [[-np.pi / 2, 0.0]], (np.pi / 12, np.pi / 12), 5 * np.pi, 10.0, 100.0)


def bank_of(means, var):
    means = np.asarray(means, dtype=float)
    return cc.KalmanBank(means, np.tile(var * np.eye(9), (len(means), 1, 1)), DT)


def lost_state(x=20.0, y=50.0, z=0.0):
    s = np.zeros(9)
    s[POSITION] = x, y, z
    return s


def test_cloud_follows_the_filters_prediction_while_nothing_is_looked_at():
    """Independent of the sampling code: without informative looks the cloud's mean and
    covariance are the Kalman prediction's (within sampling error)."""
    rig = one_camera_above_origin()
    bank = bank_of([lost_state()], 4.0)
    beliefs = LostBeliefs(1, bank.transition, bank.process_noise, particles=4000, start=3.0, seed=1)
    seen = np.zeros(1, dtype=bool)
    look_away = np.array([[0.0, 0.0]])  # straight down: the object is 20 m off to the side, out of view
    beliefs.update(rig, look_away, seen, bank.means, bank.covs, cc.lambda_max(bank.position_covs), bank.restarts)
    assert beliefs.active[0]
    for _ in range(40):
        bank.predict()
        beliefs.predict()
        beliefs.update(rig, look_away, seen, bank.means, bank.covs, cc.lambda_max(bank.position_covs), bank.restarts)
    x, w = beliefs.states[0], beliefs.weights[0]
    mean = w @ x
    cov = (x - mean).T @ ((x - mean) * w[:, None])
    sd = np.sqrt(np.diag(bank.covs[0]))
    assert np.all(np.abs(mean - bank.means[0]) < 4 * sd / np.sqrt(4000))
    np.testing.assert_allclose(np.diag(cov)[POSITION], np.diag(bank.covs[0])[POSITION], rtol=0.1)


def test_an_empty_look_moves_the_belief_out_of_the_view():
    rig = one_camera_above_origin()
    bank = bank_of([lost_state(15.0, 50.0, 0.0)], 9.0)  # 50 m below the camera, 15 m aside; σ = 3 m
    beliefs = LostBeliefs(1, bank.transition, bank.process_noise, particles=2000, start=3.0, miss_weight=0.0, seed=2)
    seen = np.zeros(1, dtype=bool)
    lam = cc.lambda_max(bank.position_covs)
    beliefs.update(rig, np.array([[np.pi / 2, 0.0]]), seen, bank.means, bank.covs, lam, bank.restarts)  # looking up
    start = beliefs.states[0].copy()
    # a look at the predicted position that finds nothing
    angles = local_angles(rig, bank.positions[:, None, :])[:, 0, 0, :]
    beliefs.update(rig, angles, seen, bank.means, bank.covs, lam, bank.restarts)
    pts = start[:, POSITION][:, None, :]
    inside = in_view(rig, np.broadcast_to(angles[:, None, :], (1, 1, 2)), pts)[0, :, 0]
    assert 0.05 < inside.mean() < 0.95
    w = beliefs.weights[0]
    if 1.0 / np.sum(w * w) >= 1000:  # not resampled: the particles in view carry no weight
        assert np.all(w[inside] == 0) and w.sum() == pytest.approx(1.0)
    # either way, the belief now lies outside the view that was searched
    now = beliefs.states[0][:, POSITION][:, None, :]
    assert not np.any(in_view(rig, np.broadcast_to(angles[:, None, :], (1, 1, 2)), now)[0, :, 0] & (w > 0))


def test_clouds_start_above_the_threshold_and_end_when_seen_found_or_restarted():
    rig = one_camera_above_origin()
    bank = bank_of([lost_state(), lost_state(-20.0), lost_state(0.0, 30.0, 20.0)], 1.0)
    bank.covs[1] *= 5.0
    bank.covs[2] *= 5.0
    beliefs = LostBeliefs(3, bank.transition, bank.process_noise, particles=50, start=3.0, seed=0)
    up = np.array([[np.pi / 2, 0.0]])
    lam = cc.lambda_max(bank.position_covs)
    beliefs.update(rig, up, np.array([False, False, True]), bank.means, bank.covs, lam, bank.restarts)
    np.testing.assert_array_equal(beliefs.active, [False, True, False])  # λ 1 ≤ 3; λ 5 but seen
    beliefs.update(rig, up, np.array([False, False, False]), bank.means, bank.covs, lam, bank.restarts)
    np.testing.assert_array_equal(beliefs.active, [False, True, True])
    bank.reset([2], lost_state()[None], 5.0 * np.eye(9)[None])  # a new object in object 2's place
    beliefs.update(rig, up, np.array([False, True, False]), bank.means, bank.covs, lam, bank.restarts)
    np.testing.assert_array_equal(beliefs.active, [False, False, True])  # 1 seen; 2 restarted, redrawn
    np.testing.assert_allclose(beliefs.weights[2], 1 / 50)
    beliefs.update(rig, up, np.zeros(3, dtype=bool), bank.means, bank.covs, lam, bank.restarts)
    np.testing.assert_array_equal(beliefs.active, [False, True, True])  # 1 unseen again: a new cloud
    beliefs.update(rig, up, np.zeros(3, dtype=bool), bank.means, bank.covs, np.array([1.0, 2.0, 9.0]), bank.restarts)
    np.testing.assert_array_equal(beliefs.active, [False, False, True])  # 1 found by its filter: λ_max ≤ 3


def test_resampling_keeps_the_weighted_cloud():
    bank = bank_of([lost_state()], 9.0)
    beliefs = LostBeliefs(1, bank.transition, bank.process_noise, particles=5000, seed=3)
    beliefs._draw(np.array([0]), bank.means, bank.covs)
    w = np.exp(-0.5 * ((beliefs.states[0, :, 0] - 22.0) / 1.0) ** 2)
    beliefs.weights[0] = w / w.sum()
    before = beliefs.weights[0] @ beliefs.states[0]
    beliefs._resample(np.array([0]))
    np.testing.assert_allclose(beliefs.weights[0], 1 / 5000)
    after = beliefs.states[0].mean(axis=0)
    assert abs(after[0] - before[0]) < 0.05 and abs(after[3] - before[3]) < 0.2


def test_clusters_are_weighted_means_that_share_the_whole_weight():
    bank = bank_of([lost_state()], 1.0)
    beliefs = LostBeliefs(1, bank.transition, bank.process_noise, particles=700, seed=4)
    beliefs._draw(np.array([0]), bank.means, bank.covs)
    blobs = np.repeat(np.arange(7), 100)
    beliefs.states[0, :, 0] = 50.0 * blobs + np.random.default_rng(0).normal(0, 0.1, 700)  # seven blobs in x
    w = blobs + 1.0  # blob b carries (b + 1) / 28 of the weight
    beliefs.weights[0] = w / w.sum()
    centres, shares = beliefs.clusters_of(0)
    assert shares.sum() == pytest.approx(1.0)
    # every blob is a cluster of its own, at the blob's weighted mean state, with the blob's weight
    for b in range(7):
        c = np.argmin(np.abs(centres[:, 0] - 50.0 * b))
        assert abs(centres[c, 0] - 50.0 * b) < 0.1 and shares[c] == pytest.approx((b + 1) / 28)
        members = blobs == b
        np.testing.assert_allclose(centres[c], w[members] @ beliefs.states[0, members] / w[members].sum())
    pos, sh = beliefs.search_positions(0, 4)  # the same clusters (in another order), moved by F^k
    order, again = np.argsort(centres[:, 0]), np.argsort(pos[:, 0, 0])
    np.testing.assert_allclose(sh[again], shares[order])
    for k in range(4):
        moved = centres @ np.linalg.matrix_power(bank.transition, k).T
        np.testing.assert_allclose(pos[again, k], moved[order][:, POSITION], atol=1e-9)


def test_searched_objects_with_a_cloud_are_searched_on_its_clusters():
    rig = one_camera_above_origin()
    n, p = 3, 6
    bank = bank_of([lost_state(), lost_state(-20.0), lost_state(0.0, 30.0, 20.0)], 30.0)
    pos, cov, lam = bank.forecast(p, return_lambda_max=True)
    targets = search_targets(rig, pos, cov, lam, 2, 1.5, 0.5, 2)
    assert targets.searched.size == 2
    beliefs = LostBeliefs(n, bank.transition, bank.process_noise, particles=200, seed=5)
    with_cloud = targets.searched[0]
    beliefs._draw(np.array([with_cloud]), bank.means[[with_cloud]], bank.covs[[with_cloud]])
    out = belief_search_targets(targets, beliefs)
    np.testing.assert_array_equal(out.objects, targets.objects)
    for slot, j in enumerate(targets.searched):
        rows = np.concatenate([[j], n + 6 * slot + np.arange(6)])
        assert out.share[rows].sum() == pytest.approx(1.0)
        if j == with_cloud:
            assert not np.allclose(out.positions[rows], targets.positions[rows])
            # the cluster means move with the motion model: step k is F^k of step 0's state
        else:  # no cloud: the Gaussian search points stay
            np.testing.assert_array_equal(out.positions[rows], targets.positions[rows])
            np.testing.assert_array_equal(out.share[rows], targets.share[rows])
    # the improved mode's inputs search on the cloud too (k-means draws its own seeds: not the same points)
    inputs = cycle_inputs("improved", rig, pos, cov, lam, 2, ImprovedPolicy(), beliefs=beliefs)
    rows = np.concatenate([[with_cloud], n + np.arange(6)])
    assert not np.allclose(inputs["targets"].positions[rows], targets.positions[rows])
    plain = cycle_inputs("improved", rig, pos, cov, lam, 2, ImprovedPolicy())
    np.testing.assert_array_equal(plain["targets"].positions[rows], targets.positions[rows])


def test_belief_search_rejects_targets_and_beliefs_that_do_not_fit():
    rig = one_camera_above_origin()
    bank = bank_of([lost_state(), lost_state(-20.0)], 30.0)
    pos, cov, lam = bank.forecast(6, return_lambda_max=True)
    targets = search_targets(rig, pos, cov, lam, 2, 1.5, 0.5, 2)
    assert targets.searched.size == 2
    beliefs = LostBeliefs(2, bank.transition, bank.process_noise, particles=50, seed=1)
    short = SearchTargets(targets.positions[:-1], targets.objects[:-1], targets.share[:-1], targets.searched)
    with pytest.raises(ValueError, match="targets: expected 2 objects and 6 points"):
        belief_search_targets(short, beliefs)
    swept = SearchTargets(targets.positions, targets.objects, targets.share, targets.searched, np.array([0]))
    with pytest.raises(ValueError, match="targets: must not have sweep points"):
        belief_search_targets(swept, beliefs)
    np.testing.assert_array_equal(targets.not_searched(3), [False, False, True])
    for bad in (1, -1):
        with pytest.raises(ValueError, match="^n: "):
            targets.not_searched(bad)
    three = LostBeliefs(2, bank.transition, bank.process_noise, particles=50, clusters=3, seed=1)
    with pytest.raises(ValueError, match="beliefs: 7 clusters"):
        belief_search_targets(targets, three)


def test_beliefs_reject_bad_arguments():
    bank = bank_of([lost_state()], 1.0)
    f, q = bank.transition, bank.process_noise
    for kwargs, needle in [
        (dict(particles=5), "particles"),
        (dict(start=0.0), "start"),
        (dict(miss_weight=1.0), "miss_weight"),
        (dict(clusters=0), "clusters"),
    ]:
        with pytest.raises(ValueError, match=needle):
            LostBeliefs(1, f, q, **kwargs)
    with pytest.raises(ValueError, match="transition"):
        LostBeliefs(1, f[:3], q)
    beliefs = LostBeliefs(1, f, q)
    rig = one_camera_above_origin()
    with pytest.raises(ValueError, match="seen"):
        beliefs.update(rig, np.zeros((1, 2)), np.zeros(2, dtype=bool), bank.means, bank.covs, np.ones(1), bank.restarts)
    with pytest.raises(ValueError, match="no cloud"):
        beliefs.clusters_of(0)


def test_the_controller_keeps_beliefs_only_where_the_improved_search_uses_them():
    from scenarios import paper_rig

    rig = paper_rig()
    bank = bank_of([lost_state()], 1.0)
    assert cc.RecedingHorizon(rig, bank, DT, mode="improved").beliefs is not None
    assert cc.RecedingHorizon(rig, bank, DT, mode="paper").beliefs is None
    assert cc.RecedingHorizon(rig, bank, DT, mode="improved", policy=ImprovedPolicy(max_searched=0)).beliefs is None
    truth = lambda q: np.zeros((1, q, 3))
    assert cc.RecedingHorizon(rig, bank, DT, mode="improved", truth=truth).beliefs is None
    with pytest.raises(ValueError, match="seed"):
        cc.RecedingHorizon(rig, bank, DT, mode="paper", seed=-1)
