"""The paper's experiment world (docs/method.md §8): cameras above a
field of ballistic objects."""

from __future__ import annotations

import copy

import numpy as np

from .._numpy.kalman import POSITION, transition
from .._validate import positive_int
from ..geometry import in_view
from ..rig import CameraRig
from ..scenario import Scenario


class PaperWorld:
    """True object states, their random-acceleration motion, respawning, and measurements.

    The random generator is drawn in a fixed order: camera placement first, then the initial
    objects, then per step the motion noise, measurement noise and respawns. So with one seed
    the camera placement is the same for every object count, and a placement fixed by
    ``cameras.positions`` leaves the objects as they were.
    """

    def __init__(self, scenario: Scenario, objects: int, seed: int):
        self.scenario = s = scenario
        c = s.cameras
        self.n = positive_int("objects", objects)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        # drawn even when cameras.positions fixes them, so that the objects stay the seed's: one
        # seed then compares camera placements on the same flights
        xz = self.rng.normal(0.0, np.sqrt(c.xz_variance), size=(c.count, 2))
        if c.positions:
            xz = np.array(c.positions, dtype=np.float64)
        positions = np.column_stack([xz[:, 0], np.full(c.count, c.height), xz[:, 1]])
        mount = np.tile(c.mount, (c.count, 1))
        self.rig = CameraRig(positions, mount, c.fov, c.angle_limit, c.rate_limit, c.accel_limit)
        self.transition = transition(s.run.dt)
        self.states = self.spawn(self.n)
        self.respawned = np.zeros(self.n, dtype=bool)

    def spawn(self, count: int) -> np.ndarray:
        """(count, 9) new objects on the ground, flying up toward the cameras."""
        o = self.scenario.objects
        st = np.zeros((count, 9))
        st[:, 0] = self.rng.normal(0.0, np.sqrt(o.spawn_xz_variance), count)
        st[:, 6] = self.rng.normal(0.0, np.sqrt(o.spawn_xz_variance), count)
        st[:, 1] = self.rng.normal(0.0, np.sqrt(o.spawn_vxz_variance), count)
        st[:, 7] = self.rng.normal(0.0, np.sqrt(o.spawn_vxz_variance), count)
        st[:, 4] = self.rng.uniform(o.spawn_vy_min, o.spawn_vy_max, count)
        st[:, 5] = -o.gravity
        return st

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) true positions."""
        return self.states[:, POSITION]

    def step(self) -> np.ndarray:
        """Advance one step (43); objects back at height 0 are replaced. Returns the respawn mask."""
        s = self.scenario
        g = np.array([0.5 * s.run.dt * s.run.dt, s.run.dt, 1.0])
        noise = self.rng.normal(0.0, np.sqrt(s.objects.accel_noise_var), size=(self.n, 3))
        self.states = self.states @ self.transition.T + (noise[:, :, None] * g[None, None, :]).reshape(self.n, 9)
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
        visible = in_view(self.rig, camera_angles[:, None, :], self.positions[:, None, :])[:, :, 0]
        z = self.positions + self._measurement_noise()
        return visible, np.asarray(visible.any(axis=0)), z

    def _measurement_noise(self) -> np.ndarray:
        return self.rng.normal(0.0, np.sqrt(self.scenario.tracking.meas_var), size=(self.n, 3))

    def future_positions(self, steps: int) -> np.ndarray:
        """(n, steps, 3) true positions now (step 0) and after 1..steps−1 further steps, as the
        closed loop (one :meth:`step` and one :meth:`observe` per step) will produce them; the
        world is unchanged. A respawned object's rows continue with its replacement. For the
        clairvoyant planner (``planner.clairvoyant``), a diagnostic."""
        steps = positive_int("steps", steps)
        ahead = copy.deepcopy(self)  # same generator state: the same draws, in the same order
        out = np.empty((self.n, steps, 3))
        out[:, 0] = self.positions
        for k in range(1, steps):
            ahead.step()
            out[:, k] = ahead.positions
            ahead._measurement_noise()  # observe's draw: the camera angles do not change it
        return out
