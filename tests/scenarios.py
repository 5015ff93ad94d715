"""Small random planning instances shared by the tests."""

from __future__ import annotations

import os

import numpy as np

import camcoord_rs as cc


def paper_rig(m=2, seed=0, fov=np.pi / 12):
    rng = np.random.default_rng(seed)
    xz = rng.normal(0, np.sqrt(30), size=(m, 2))
    pos = np.column_stack([xz[:, 0], np.full(m, 100.0), xz[:, 1]])
    mount = np.tile([-np.pi / 2, 0.0], (m, 1))
    return cc.CameraRig(pos, mount, (fov, fov), 5 * np.pi, 10.0, 100.0)


def objects_near(rig, n, p, seed=0, spread=20.0, height=(20.0, 80.0), dt=0.02):
    """n objects moving on straight lines under the cameras, (n, p, 3)."""
    rng = np.random.default_rng(seed)
    start = np.column_stack([rng.normal(0, spread, n), rng.uniform(*height, n), rng.normal(0, spread, n)])
    vel = rng.normal(0, 10, size=(n, 3))
    t = dt * np.arange(p)
    return start[:, None, :] + vel[:, None, :] * t[None, :, None]


def weights_for(n, p, seed=0):
    rng = np.random.default_rng(seed)
    lam = rng.uniform(0.5, 5.0, n)
    return (p - np.arange(p))[None, :] * lam[:, None]


#: Multiplies every property test's example count: ``CAMCOORD_FUZZ_SCALE=100 python -m pytest``
#: is the long fuzz run (docs/robustness.md); the default keeps the suite quick.
FUZZ_SCALE = max(int(os.environ.get("CAMCOORD_FUZZ_SCALE", "1")), 1)


def examples(n: int) -> int:
    """A property test's example count: ``n`` times :data:`FUZZ_SCALE`."""
    return n * FUZZ_SCALE
