"""Stone Soup integration (``pip install "camcoord_rs[stonesoup]"``, docs/stonesoup.md): an
actionable pan/tilt camera in Stone Soup's terms and a sensor manager that plans all cameras
jointly with :func:`camcoord_rs.plan`.

Frames: Stone Soup's positions are (x, y, z) with z up, read from the state vectors through
``position_mapping``; the package's frame has y up (docs/method.md §1), so a Stone Soup position
(x, y, z) is the package's (x, z, y). A camera's ``pointing`` is its (tilt, pan) offset from its
mount in radians, the package's (φ, θ).
"""

from __future__ import annotations

import datetime
from collections.abc import Iterator

import numpy as np

try:
    from stonesoup.base import Property
    from stonesoup.models.measurement.linear import LinearGaussian
    from stonesoup.sensor.sensor import SimpleSensor
    from stonesoup.sensormanager.action import Action, ActionableProperty, ActionGenerator
    from stonesoup.sensormanager.base import SensorManager
    from stonesoup.types.array import CovarianceMatrix, StateVector
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError('camcoord_rs.stonesoup needs Stone Soup: pip install "camcoord_rs[stonesoup]"') from exc

from ._validate import positive_int
from .geometry import in_view
from .planner import plan
from .rig import CameraRig, CameraState
from .tracking import paper_weights

#: Stone Soup (x, y, z), z up -> the package's (x, y, z), y up.
_TO_PACKAGE = (0, 2, 1)


def to_package_frame(positions) -> np.ndarray:
    """(..., 3) Stone Soup positions (z up) as the package's (y up)."""
    return np.asarray(positions, dtype=np.float64)[..., _TO_PACKAGE]


class FollowPointing(Action):
    """Follow a pointing trajectory: the (tilt, pan) ``angles`` (k, 2) at ``times`` (k
    datetimes), linearly between them, the last one held until ``end_time``."""

    times: tuple = Property(readonly=True, doc="Datetimes of the trajectory's steps.")
    angles: np.ndarray = Property(readonly=True, doc="(k, 2) pointing (tilt, pan) offsets in rad.")

    def pointing_at(self, timestamp: datetime.datetime) -> np.ndarray:
        """(tilt, pan) at ``timestamp``."""
        seconds = np.array([(t - self.times[0]).total_seconds() for t in self.times])
        at = (timestamp - self.times[0]).total_seconds()
        return np.array([np.interp(at, seconds, self.angles[:, axis]) for axis in range(2)])

    def act(self, current_time, timestamp, init_value, **kwargs):
        return StateVector(self.pointing_at(timestamp))


class PointingActionsGenerator(ActionGenerator):
    """The pointings a camera can reach by ``end_time`` at its rate limits, on a grid of
    ``resolution`` rad per axis, each reached in a straight line at full rate and then held; what
    Stone Soup's own managers choose among."""

    def __contains__(self, item) -> bool:
        if isinstance(item, FollowPointing):
            item = item.target_value
        lo, hi = self._reach()
        value = np.asarray(item, dtype=np.float64).ravel()
        return bool(np.all(value >= lo - 1e-9) and np.all(value <= hi + 1e-9))

    def _reach(self):
        cam = self.owner
        span = max((self.end_time - self.start_time).total_seconds(), 0.0)
        now = np.asarray(self.current_value, dtype=np.float64).ravel()
        fastest = cam.fastest_rates
        lo = np.maximum(now - fastest * span, cam.angle_limits[:, 0])
        hi = np.minimum(now + fastest * span, cam.angle_limits[:, 1])
        return lo, hi

    def _towards(self, target) -> FollowPointing:
        cam = self.owner
        now = np.asarray(self.current_value, dtype=np.float64).ravel()
        target = np.asarray(target, dtype=np.float64)
        travel = float(np.max(np.abs(target - now) / cam.fastest_rates)) if np.any(target != now) else 0.0
        arrive = self.start_time + datetime.timedelta(seconds=travel)
        return FollowPointing(
            generator=self,
            end_time=self.end_time,
            target_value=StateVector(target),
            times=(self.start_time, max(arrive, self.start_time + datetime.timedelta(microseconds=1))),
            angles=np.stack([now, target]),
        )

    @property
    def default_action(self) -> FollowPointing:
        return self._towards(np.asarray(self.current_value, dtype=np.float64).ravel())

    def __iter__(self) -> Iterator[FollowPointing]:
        lo, hi = self._reach()
        res = self.resolution or np.radians(5)
        grids = [np.unique(np.append(np.arange(lo[a], hi[a], res), hi[a])) for a in range(2)]
        for tilt in grids[0]:
            for pan in grids[1]:
                yield self._towards([tilt, pan])


class PanTiltCamera(SimpleSensor):
    """A pan/tilt camera in Stone Soup's terms: it detects the positions of the truths inside its
    field of view, with Gaussian noise (a :class:`~stonesoup.models.measurement.linear.
    LinearGaussian` on the position, which Stone Soup's Kalman updaters take), and points where
    its ``pointing`` actions say."""

    position_mapping: tuple = Property(default=(0, 2, 4), doc="Indices of x, y, z (z up) in a state vector.")
    ndim_state: int = Property(default=6, doc="Dimension of the truths' state vectors.")
    noise_covar: CovarianceMatrix = Property(default=None, doc="(3, 3) measurement noise; default 0.5² I.")
    mount: np.ndarray = Property(default=None, doc="(2,) mount (elevation, azimuth), rad; default straight down.")
    fov: np.ndarray = Property(default=None, doc="(2,) full fields of view, rad; default π/12 on both axes.")
    angle_limits: np.ndarray = Property(default=None, doc="(2, 2) offset bounds per axis, rad; default ±5π.")
    rate_limits: np.ndarray = Property(default=None, doc="(2, 2) rate bounds per axis, rad/s; default ±10.")
    accel_limits: np.ndarray = Property(default=None, doc="(2, 2) acceleration bounds, rad/s²; default ±100.")
    resolution: float = Property(default=np.radians(5), doc="Grid of the pointings Stone Soup's managers try.")
    pointing: StateVector = ActionableProperty(
        generator_cls=PointingActionsGenerator,
        generator_kwargs_mapping={"resolution": "resolution"},
        default=None,
        doc="(tilt, pan) offsets from the mount, rad.",
    )

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        defaults = {
            "mount": np.array([-np.pi / 2, 0.0]),
            "fov": np.full(2, np.pi / 12),
            "angle_limits": np.tile([-5 * np.pi, 5 * np.pi], (2, 1)),
            "rate_limits": np.tile([-10.0, 10.0], (2, 1)),
            "accel_limits": np.tile([-100.0, 100.0], (2, 1)),
        }
        for name, value in defaults.items():
            setattr(self, name, value if getattr(self, name) is None else np.asarray(getattr(self, name), float))
        if self.noise_covar is None:
            self.noise_covar = CovarianceMatrix(0.25 * np.eye(3))
        if self.pointing is None:
            self.pointing = StateVector([0.0, 0.0])

    @property
    def fastest_rates(self) -> np.ndarray:
        """(2,) the rate each axis reaches in either direction, rad/s."""
        return np.minimum(-self.rate_limits[:, 0], self.rate_limits[:, 1])

    @property
    def rig(self) -> CameraRig:
        """This camera alone as a :class:`~camcoord_rs.CameraRig` (the package's frame), kept
        while its position and limits stay the same: every detectability test of a measurement
        asks for it."""
        key = b"".join(
            np.ascontiguousarray(a, dtype=np.float64).tobytes()
            for a in (self.position, self.mount, self.fov, self.angle_limits, self.rate_limits, self.accel_limits)
        )
        cached = getattr(self, "_rig", None)
        if cached is None or cached[0] != key:
            cached = (key, camera_rig([self]))
            self._rig = cached
        return cached[1]

    @property
    def measurement_model(self) -> LinearGaussian:
        return LinearGaussian(ndim_state=self.ndim_state, mapping=self.position_mapping, noise_covar=self.noise_covar)

    def is_detectable(self, state, measurement_model=None) -> bool:
        where = to_package_frame(np.asarray(state.state_vector, dtype=np.float64)[list(self.position_mapping), 0])
        angles = np.asarray(self.pointing, dtype=np.float64).reshape(1, 1, 2)
        return bool(in_view(self.rig, angles, where[None, None, :])[0, 0, 0])

    def is_clutter_detectable(self, state) -> bool:
        return True


def camera_rig(cameras) -> CameraRig:
    """The :class:`~camcoord_rs.CameraRig` of ``cameras`` (:class:`PanTiltCamera`), in the
    package's frame."""
    cams = list(cameras)
    positions = [to_package_frame(np.asarray(c.position, dtype=np.float64).ravel()) for c in cams]
    return CameraRig(
        np.array(positions),
        np.array([c.mount for c in cams]),
        np.array([c.fov for c in cams]),
        np.array([c.angle_limits for c in cams]),
        np.array([c.rate_limits for c in cams]),
        np.array([c.accel_limits for c in cams]),
    )


def track_forecast(tracks, position_mapping, velocity_mapping, dt: float, steps: int, accel_noise: float):
    """Positions (n, steps, 3) and covariances (n, steps, 3, 3) in the package's frame of Stone
    Soup ``tracks`` (their latest Gaussian states, any state dimension), moving at constant
    velocity (``velocity_mapping``; None: standing still) with white acceleration noise of
    spectral density ``accel_noise`` (m²/s³). A degenerate or asymmetric covariance is made
    symmetric and positive definite (eigenvalues at least 1e-9)."""
    n = len(tracks)
    pos = np.zeros((n, steps, 3))
    cov = np.zeros((n, steps, 3, 3))
    t = dt * np.arange(steps)
    p_idx = list(position_mapping)
    v_idx = list(velocity_mapping) if velocity_mapping is not None else None
    for j, track in enumerate(tracks):
        state = track.state if hasattr(track, "state") else track
        x = np.asarray(state.state_vector, dtype=np.float64).ravel()
        full = np.asarray(getattr(state, "covar", np.zeros((x.size, x.size))), dtype=np.float64)
        full = 0.5 * (full + full.T)
        p0 = x[p_idx]
        v0 = x[v_idx] if v_idx else np.zeros(3)
        pp = full[np.ix_(p_idx, p_idx)]
        pv = full[np.ix_(p_idx, v_idx)] if v_idx else np.zeros((3, 3))
        vv = full[np.ix_(v_idx, v_idx)] if v_idx else np.zeros((3, 3))
        pos[j] = p0 + t[:, None] * v0
        c = pp + t[:, None, None] * (pv + pv.T) + (t**2)[:, None, None] * vv
        c += (accel_noise * t**3 / 3.0)[:, None, None] * np.eye(3)
        vals, vecs = np.linalg.eigh(0.5 * (c + np.swapaxes(c, 1, 2)))
        cov[j] = (vecs * np.maximum(vals, 1e-9)[:, None, :]) @ np.swapaxes(vecs, 1, 2)
    perm = list(_TO_PACKAGE)
    return pos[..., perm], cov[..., perm, :][..., perm]


class CamcoordSensorManager(SensorManager):
    """Plans every :class:`PanTiltCamera` of ``sensors`` jointly with :func:`camcoord_rs.plan`:
    the tracks' forecast over ``horizon`` steps of ``dt`` seconds (:func:`track_forecast`),
    weighted by their uncertainty (eq. (41), :func:`camcoord_rs.paper_weights`), one plan under
    ``time_limit`` seconds (or ``work_limit`` look-search rounds); each camera's action follows
    its planned pointing."""

    dt: float = Property(default=0.1, doc="Planning step, seconds.")
    horizon: int = Property(default=30, doc="Planning steps p.")
    time_limit: float = Property(default=0.3, doc="Seconds per decision (plan's time_limit).")
    work_limit: int = Property(default=0, doc="> 0: look-search rounds instead of a time limit.")
    position_mapping: tuple = Property(default=(0, 2, 4), doc="Indices of x, y, z (z up) in a track's state.")
    velocity_mapping: tuple = Property(default=(1, 3, 5), doc="Indices of the velocities, or None.")
    accel_noise: float = Property(default=1.0, doc="Spectral density of the forecast's acceleration noise.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._last: tuple | None = None  # (cameras, plan, start time)
        #: the latest decision's plan (a :class:`camcoord_rs.Plan`), for inspection
        self.last_plan = None

    def _cameras(self) -> list:
        cams = [s for s in self.sensors if isinstance(s, PanTiltCamera)]
        if len(cams) != len(self.sensors) or not cams:
            raise ValueError("sensors: the manager plans PanTiltCamera sensors only, at least one")
        return sorted(cams, key=id)

    def _state(self, cams, rig: CameraRig, start) -> CameraState:
        angles = np.array([np.asarray(c.pointing, dtype=np.float64).ravel() for c in cams])
        rates = np.zeros_like(angles)
        if self._last is not None and self._last[0] == cams:
            _, last, began = self._last
            k = (start - began).total_seconds() / self.dt
            if abs(k - round(k)) < 1e-6 and 0 <= round(k) < last.p:
                rates = last.rates[:, int(round(k))]
        return CameraState(
            np.clip(angles, rig.angle_limits[..., 0], rig.angle_limits[..., 1]),
            np.clip(rates, rig.rate_limits[..., 0], rig.rate_limits[..., 1]),
            np.zeros_like(angles),
        )

    def choose_actions(self, tracks, timestamp, nchoose=1, **kwargs):
        """One configuration {camera: [action]} whose actions make the cameras follow the plan
        until ``timestamp``, as a list (Stone Soup's form); ``nchoose`` above 1 repeats it."""
        cams = self._cameras()
        horizon = positive_int("horizon", self.horizon, minimum=2)
        tracks = list(tracks)
        # cameras that have not acted yet start from the tracks' latest time (else Stone Soup's
        # first act() would only set their clocks and the first interval would pass unplanned)
        stamps = [t.state.timestamp for t in tracks if getattr(t.state, "timestamp", None) is not None]
        start = next((c.timestamp for c in cams if c.timestamp is not None), max(stamps, default=timestamp))
        for cam in cams:
            if cam.timestamp is None:
                cam.timestamp = start
        rig = camera_rig(cams)
        positions, covs = track_forecast(
            tracks, self.position_mapping, self.velocity_mapping, self.dt, horizon, self.accel_noise
        )
        state = self._state(cams, rig, start)
        weights = paper_weights(covs) if len(tracks) else np.zeros((0, horizon))
        settings = dict(work_limit=self.work_limit) if self.work_limit else dict(time_limit=self.time_limit)
        planned = plan(rig, state, positions, weights, self.dt, **settings)
        self._last, self.last_plan = (cams, planned, start), planned
        times = tuple(start + datetime.timedelta(seconds=self.dt * k) for k in range(planned.p))
        config = {}
        for i, cam in enumerate(cams):
            generator = next(g for g in cam.actions(timestamp, start) if g.attribute == "pointing")
            config[cam] = [
                FollowPointing(
                    generator=generator,
                    end_time=timestamp,
                    target_value=StateVector(planned.angles[i, -1]),
                    times=times,
                    angles=planned.angles[i],
                )
            ]
        return [config] * max(int(nchoose), 1)
