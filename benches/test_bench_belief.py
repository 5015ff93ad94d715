"""Particle beliefs of lost objects (camcoord_rs.belief, NumPy only): what they add to the closed
loop. ``predict_update``: one step of three lost objects' clouds (1000 particles each; done every
step, outside the planning budget; a step lasts 20 ms); ``search_positions``: the clusters of one
searched object over a 30-step horizon (inside each cycle's 0.1 s, for at most two objects).
``pytest benches/test_bench_belief.py --benchmark-only``."""

import numpy as np
import pytest

import camcoord_rs as cc
from camcoord_rs import bench

LOST = 3


@pytest.fixture(scope="module")
def beliefs():
    inputs = bench.make_inputs(2, 20, 30, seed=0)
    n = inputs.means.shape[0]
    bank = cc.KalmanBank(inputs.means, np.tile(np.eye(9), (n, 1, 1)), bench.DT)
    bank.covs[:LOST] *= 30.0  # the first three objects lost
    seen = np.zeros(n, dtype=bool)
    b = cc.LostBeliefs(n, bank.transition, bank.process_noise)
    lam = cc.lambda_max(bank.position_covs)
    angles = inputs.state.angles
    b.update(inputs.rig, angles, seen, bank.means, bank.covs, lam, bank.restarts)
    assert b.active.sum() == LOST
    return b, (inputs.rig, angles, seen, bank.means, bank.covs, lam, bank.restarts)


def test_predict_update(benchmark, beliefs):
    b, args = beliefs
    benchmark.group = f"beliefs-{LOST}x1000"
    benchmark.extra_info.update(group="beliefs", impl="predict_update")

    def step():
        b.predict()
        b.update(*args)

    benchmark(step)
    assert b.active.sum() == LOST


def test_search_positions(benchmark, beliefs):
    b, _ = beliefs
    benchmark.group = f"beliefs-{LOST}x1000"
    benchmark.extra_info.update(group="beliefs", impl="search_positions")
    positions, shares = benchmark(b.search_positions, 0, 30)
    assert positions.shape == (7, 30, 3) and shares.sum() == pytest.approx(1.0)
