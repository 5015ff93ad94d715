"""The paper's experiment world (SPEC §8): two cameras above a field of ballistic objects."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._numpy.kalman import POSITION, transition
from .._validate import positive_int, positive_scalar
from ..geometry import in_view
from ..rig import CameraRig


@dataclass(frozen=True)
class PaperScenario:
    """Parameters of the paper's experiment (SPEC §8); every default is the paper's.

    Lengths in world units, angles in rad, time in the paper's (dimensionless) units.
    "variance" fields are variances (std = sqrt), SPEC §8 **decision**.
    """

    objects: int = 5
    steps: int = 500
    seed: int = 0
    cameras: int = 2
    camera_height: float = 100.0
    camera_xz_variance: float = 30.0
    fov: float = np.pi / 12
    angle_limit: float = 5 * np.pi
    rate_limit: float = 10.0
    accel_limit: float = 100.0
    spawn_xz_variance: float = 20.0
    spawn_vxz_variance: float = 15.0
    spawn_vy_range: tuple[float, float] = (30.0, 60.0)
    gravity: float = 9.8
    dt: float = 0.02
    horizon: int = 30
    execute: int = 15
    accel_noise_var: float = 0.1
    meas_var: float = 1e-3
    time_limit: float = 10.0
    mip_rel_gap: float = 1e-4

    def __post_init__(self):
        positive_int("objects", self.objects)
        positive_int("steps", self.steps)
        positive_int("cameras", self.cameras)
        positive_int("horizon", self.horizon, minimum=2)
        positive_int("execute", self.execute)
        if self.execute >= self.horizon:
            raise ValueError(f"execute: must be < horizon ({self.horizon}), got {self.execute}")
        for name in ("camera_xz_variance", "fov", "angle_limit", "rate_limit", "accel_limit", "spawn_xz_variance",
                     "spawn_vxz_variance", "dt", "accel_noise_var", "meas_var", "time_limit"):
            positive_scalar(name, getattr(self, name))
        lo, hi = self.spawn_vy_range
        if not (0 < lo <= hi):
            raise ValueError(f"spawn_vy_range: need 0 < low <= high, got {self.spawn_vy_range}")


class PaperWorld:
    """True object states, their random-acceleration motion, respawning, and measurements.

    The random generator is drawn in a fixed order: camera placement first, then the initial
    objects, then per step the motion noise, measurement noise and respawns. So with one seed
    the camera placement is the same for every object count.
    """

    def __init__(self, scenario: PaperScenario):
        self.scenario = s = scenario
        self.rng = np.random.default_rng(s.seed)
        xz = self.rng.normal(0.0, np.sqrt(s.camera_xz_variance), size=(s.cameras, 2))
        positions = np.column_stack([xz[:, 0], np.full(s.cameras, s.camera_height), xz[:, 1]])
        mount = np.tile([-np.pi / 2, 0.0], (s.cameras, 1))  # looking straight down, SPEC §8 decision
        self.rig = CameraRig(positions, mount, (s.fov, s.fov), s.angle_limit, s.rate_limit, s.accel_limit)
        self.transition = transition(s.dt)
        self.states = self.spawn(s.objects)
        self.respawned = np.zeros(s.objects, dtype=bool)

    def spawn(self, count: int) -> np.ndarray:
        """(count, 9) new objects on the ground, flying up toward the cameras."""
        s = self.scenario
        st = np.zeros((count, 9))
        st[:, 0] = self.rng.normal(0.0, np.sqrt(s.spawn_xz_variance), count)
        st[:, 6] = self.rng.normal(0.0, np.sqrt(s.spawn_xz_variance), count)
        st[:, 1] = self.rng.normal(0.0, np.sqrt(s.spawn_vxz_variance), count)
        st[:, 7] = self.rng.normal(0.0, np.sqrt(s.spawn_vxz_variance), count)
        st[:, 4] = self.rng.uniform(*s.spawn_vy_range, count)
        st[:, 5] = -s.gravity
        return st

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) true positions."""
        return self.states[:, POSITION]

    def step(self) -> np.ndarray:
        """Advance one step (43); objects back at height 0 are replaced. Returns the respawn mask."""
        s = self.scenario
        g = np.array([0.5 * s.dt * s.dt, s.dt, 1.0])
        noise = self.rng.normal(0.0, np.sqrt(s.accel_noise_var), size=(s.objects, 3))
        self.states = self.states @ self.transition.T + (noise[:, :, None] * g[None, None, :]).reshape(s.objects, 9)
        self.respawned = self.states[:, 3] <= 0.0
        if self.respawned.any():
            self.states[self.respawned] = self.spawn(int(self.respawned.sum()))
        return self.respawned

    def observe(self, camera_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Which objects the cameras see now and noisy measurements of their positions.

        Parameters
        ----------
        camera_angles : (m, 2) current pointing offsets.

        Returns
        -------
        visible : (m, n) bool, in_view_any : (n,) bool, z : (n, 3) measured positions
        """
        s = self.scenario
        visible = in_view(self.rig, camera_angles[:, None, :], self.positions[:, None, :])[:, :, 0]
        z = self.positions + self.rng.normal(0.0, np.sqrt(s.meas_var), size=(s.objects, 3))
        return visible, visible.any(axis=0), z
