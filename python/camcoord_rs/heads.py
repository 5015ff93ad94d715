"""Commands for real pan/tilt heads: a plan as time-stamped setpoints, the small protocol a head's
driver implements, a simulated head with latency, and the receding horizon run against a driver,
planning every cycle from the pose the head reports (docs/heads.md)."""

from __future__ import annotations

import json
from collections import deque
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ._validate import nonnegative_scalar, positive_int, step_duration
from .files import write_text
from .kinematics import braking_accels, integrate
from .rig import CameraRig, CameraState

if TYPE_CHECKING:
    from .horizon import RecedingHorizon
    from .planner import Plan

#: The fields of a setpoint: camera, plan step, time, then per axis (tilt = the elevation offset
#: φ, pan = the azimuth offset θ from the mount; docs/method.md §1) the angle and its rate, and
#: optionally the acceleration.
SETPOINT_FIELDS = ("camera", "step", "time", "tilt", "pan", "tilt_rate", "pan_rate")
ACCEL_FIELDS = ("tilt_accel", "pan_accel")


def setpoints(
    plan: Plan, t0: float, *, degrees: bool = False, accelerations: bool = False, steps: int | None = None
) -> np.ndarray:
    """Time-stamped setpoints of ``plan``, camera by camera and step by step: a structured array of
    m·steps records with the fields :data:`SETPOINT_FIELDS` (and :data:`ACCEL_FIELDS` with
    ``accelerations``), sorted by camera, then step.

    Parameters
    ----------
    plan : Plan
    t0 : float
        Time of the plan's step 0 (the same unit as the plan's Δt, e.g. seconds since a clock's
        epoch); step k is at t0 + k·Δt.
    degrees : bool
        Angles in degrees (rates in degrees per time unit, accelerations per time unit²) instead
        of radians.
    accelerations : bool
        Also the accelerations.
    steps : int, optional
        The first ``steps`` steps only (e.g. the executed segment), default all p.
    """
    m, p, _ = plan.angles.shape
    steps = p if steps is None else positive_int("steps", steps)
    if steps > p:
        raise ValueError(f"steps: the plan has {p} steps, got {steps}")
    t0 = float(t0)
    if not np.isfinite(t0):
        raise ValueError(f"t0: must be finite, got {t0}")
    times = t0 + plan.dt * np.arange(steps)
    return setpoint_records(
        plan.angles[:, :steps], plan.rates[:, :steps], plan.accels[:, :steps], times, degrees, accelerations
    )


def setpoint_records(angles, rates, accels, times, degrees: bool = False, accelerations: bool = False) -> np.ndarray:
    """The structured array of :func:`setpoints` from angles, rates and accelerations (m, k, 2) at
    ``times`` (k,): camera by camera, then step (``step`` counts from 0)."""
    angles, rates, accels = (np.asarray(a, dtype=np.float64) for a in (angles, rates, accels))
    m, k, _ = angles.shape
    names = SETPOINT_FIELDS + (ACCEL_FIELDS if accelerations else ())
    dtype = np.dtype([(n, np.int32 if n in ("camera", "step") else np.float64) for n in names])
    out = np.zeros(m * k, dtype=dtype)
    scale = 180.0 / np.pi if degrees else 1.0
    cam, step = np.meshgrid(np.arange(m), np.arange(k), indexing="ij")
    out["camera"], out["step"] = cam.ravel(), step.ravel()
    out["time"] = np.broadcast_to(np.asarray(times, dtype=np.float64), (m, k)).ravel()
    series = {"": angles, "_rate": rates, "_accel": accels}
    for suffix, values in series.items():
        if suffix == "_accel" and not accelerations:
            continue
        out["tilt" + suffix] = scale * values[..., 0].ravel()
        out["pan" + suffix] = scale * values[..., 1].ravel()
    return out


def write_setpoints(path, points: np.ndarray):
    """Write setpoints (:func:`setpoints`) to ``path``: CSV (``.csv``, a header line of the field
    names) or JSON (``.json``, a list of records), whole or not at all."""
    from pathlib import Path

    path = Path(path)
    names = points.dtype.names or ()
    if path.suffix == ".csv":
        rows = [",".join(names)]
        rows += [",".join(repr(row[n].item()) for n in names) for row in points]
        return write_text(path, "\n".join(rows) + "\n")
    if path.suffix == ".json":
        return write_text(path, json.dumps([{n: row[n].item() for n in names} for row in points], indent=1) + "\n")
    raise ValueError(f"path: setpoints are written as .csv or .json, got {path.name!r}")


@runtime_checkable
class PanTiltDriver(Protocol):
    """What the receding horizon needs of the heads' hardware (:func:`drive`): one driver for all
    m cameras. Implement it for your heads."""

    def send(self, points: np.ndarray) -> None:
        """Take setpoints (:func:`setpoints`): each camera follows them from their times on,
        replacing those it had for the same and later times."""

    def pose(self) -> tuple[float, CameraState]:
        """The time of the latest measured pose and the pose: angles and rates (m, 2), offsets
        from the mount in radians; accelerations as the head last applied them (zeros if it does
        not say)."""


class SimulatedHead:
    """A simulated set of pan/tilt heads for testing a driver loop: each head follows its setpoints
    ``latency`` steps late, tracking their angle and rate within the rig's rate and
    acceleration limits, and reports its pose with Gaussian noise.

    Parameters
    ----------
    rig : CameraRig
    dt : float
        Its step, the loop's Δt.
    latency : int
        Steps between a setpoint's time and the step the head acts on it (>= 0).
    pose_noise : float
        Standard deviation of the reported angles (rad); rates get it per Δt.
    seed : int
    t0 : float
        Time of its first step.

    Attributes
    ----------
    received : list of structured arrays
        Every batch of setpoints it was sent, for checks.
    """

    def __init__(self, rig: CameraRig, dt: float, latency: int = 2, pose_noise: float = 0.0, seed: int = 0, t0=0.0):
        self.rig, self.dt = rig, step_duration(dt)
        self.latency = positive_int("latency", latency, minimum=0)
        self.pose_noise = nonnegative_scalar("pose_noise", pose_noise)
        self._rng = np.random.default_rng(seed)
        self.time = float(t0)
        self.state = CameraState.zeros(rig.m)
        self.received: list[np.ndarray] = []
        self._track: dict[int, dict[int, tuple]] = {i: {} for i in range(rig.m)}  # camera -> tick -> setpoint

    def _tick(self, t: float) -> int:
        return int(round(t / self.dt))

    def send(self, points: np.ndarray) -> None:
        self.received.append(np.array(points))
        for i, track in self._track.items():  # the new setpoints replace those from their first time on
            ticks = [self._tick(float(t)) for t in points["time"][points["camera"] == i]]
            if ticks:
                for later in [t for t in track if t >= min(ticks)]:
                    del track[later]
        for row in points:
            angles = (float(row["tilt"]), float(row["pan"]))
            rates = (float(row["tilt_rate"]), float(row["pan_rate"]))
            self._track[int(row["camera"])][self._tick(float(row["time"]))] = (angles, rates)

    def step(self) -> None:
        """Advance one Δt: each head steers toward the setpoint due ``latency`` steps ago (the
        acceleration that reaches its angle and rate in one step, clipped to the limits)."""
        due = self._tick(self.time) - self.latency
        h = 0.5 * self.dt * self.dt
        accels = np.zeros((self.rig.m, 2))
        for i in range(self.rig.m):
            past = [t for t in self._track[i] if t <= due + 1]
            if not past:
                continue
            for older in [t for t in past if t < max(past)]:  # never due again: the track stays short
                del self._track[i][older]
            angle, rate = (np.asarray(v, dtype=np.float64) for v in self._track[i][max(past)])
            # the acceleration that lands on the setpoint's angle next step, and the one that
            # matches its rate; their mean, within the limits
            to_angle = (angle - self.state.angles[i] - self.dt * self.state.rates[i]) / h
            to_rate = (rate - self.state.rates[i]) / self.dt
            accels[i] = np.clip(
                0.5 * (to_angle + to_rate), self.rig.accel_limits[i, :, 0], self.rig.accel_limits[i, :, 1]
            )
        angles, rates = integrate(self.state, np.stack([accels, accels], axis=1), self.dt)
        rates = np.clip(rates[:, 1], self.rig.rate_limits[..., 0], self.rig.rate_limits[..., 1])
        angles = np.clip(angles[:, 1], self.rig.angle_limits[..., 0], self.rig.angle_limits[..., 1])
        self.state = CameraState(angles, rates, accels)
        self.time += self.dt

    def pose(self) -> tuple[float, CameraState]:
        noise = self.pose_noise * self._rng.standard_normal((2, self.rig.m, 2))
        return self.time, CameraState(
            self.state.angles + noise[0], self.state.rates + noise[1] / self.dt, self.state.accels
        )


def carried_pose(
    rig: CameraRig, pose: CameraState, sent_accels: np.ndarray, dt: float, p: int = 30
) -> CameraState | None:
    """Where the heads will be when the next plan starts: the reported ``pose`` carried through the
    accelerations ``sent_accels`` (m, L, 2) of the L steps commanded since it was measured (the
    latency) and clipped into the angle and rate bounds. Its acceleration, which the plan keeps
    for its first step, is the last one commanded, or the braking one where that would leave the
    bounds. None when no valid plan of ``p`` steps exists from it (a head far off its commands:
    the loop then plans from the commanded state)."""
    from .planner import braking_plan

    accels = np.asarray(sent_accels, dtype=np.float64)
    if accels.shape[1] == 0:
        angles, rates, last = pose.angles, pose.rates, pose.accels
    else:
        steps = np.concatenate([accels, accels[:, -1:]], axis=1)
        angles, rates = integrate(CameraState(pose.angles, pose.rates, accels[:, 0]), steps, dt)
        angles, rates, last = angles[:, -1], rates[:, -1], accels[:, -1]
    angles = np.clip(angles, rig.angle_limits[..., 0], rig.angle_limits[..., 1])
    rates = np.clip(rates, rig.rate_limits[..., 0], rig.rate_limits[..., 1])
    last = np.clip(last, rig.accel_limits[..., 0], rig.accel_limits[..., 1])
    for accel in (last, braking_accels(rig, angles, rates, 1, dt)[:, 0]):
        state = CameraState(angles, rates, accel)
        try:
            braking_plan(rig, state, 0, p, dt, "")
        except ValueError:
            continue
        return state
    return None


def drive(ctrl: RecedingHorizon, driver: PanTiltDriver, steps: int, latency: int = 0, t0: float = 0.0, on_step=None):
    """Run the receding horizon ``ctrl`` against ``driver`` for ``steps`` steps.

    Every cycle plans from the pose the driver reports, carried through the commands of the
    steps since the pose's timestamp (:func:`carried_pose`), not from the pose the previous plan
    commanded (unless no valid plan exists from the reported one). Its setpoints go out at once,
    stamped ``latency`` steps early: a head that acts on a setpoint ``latency`` steps after its
    time then reaches every planned pose at its planned time (the plan's step 0 is where the
    heads already are, so its first setpoints only confirm it). ``on_step(command)`` runs after
    every step with the commanded :class:`CameraState` (e.g. to advance a simulated head,
    observe and update the filters). Returns the number of plans sent."""
    steps = positive_int("steps", steps, minimum=0)
    latency = positive_int("latency", latency, minimum=0)
    if not isinstance(driver, PanTiltDriver):
        raise ValueError(f"driver: expected a PanTiltDriver (send, pose), got {type(driver).__name__}")
    sent: deque = deque(maxlen=ctrl.horizon)
    plans = 0
    for _ in range(steps):
        now = t0 + ctrl.steps_done * ctrl.dt
        if ctrl.replan_due and ctrl.current_plan is not None:
            stamp, pose = driver.pose()
            age = min(max(int(round((now - float(stamp)) / ctrl.dt)), 0), len(sent))
            recent = np.stack(list(sent)[len(sent) - age :], axis=1) if age else np.zeros((ctrl.rig.m, 0, 2))
            carried = carried_pose(ctrl.rig, pose, recent, ctrl.dt, ctrl.horizon)
            if carried is not None:
                ctrl.resync(carried)
        cycles = len(ctrl.cycles)
        command = ctrl.next_command()
        if len(ctrl.cycles) > cycles:
            assert ctrl.current_plan is not None
            driver.send(setpoints(ctrl.current_plan, now - latency * ctrl.dt))
            plans += 1
        sent.append(command.accels)
        if on_step is not None:
            on_step(command)
    return plans
