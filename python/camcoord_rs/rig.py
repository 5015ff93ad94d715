"""Camera geometry and kinematic limits (:class:`CameraRig`) and camera state (:class:`CameraState`).

Validation of the rig lives here, once: every function that takes a rig can trust it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import finite_array

#: Order of the quantities in :attr:`CameraRig.bounds` and in the MILP's columns.
QUANTITIES = ("angle", "rate", "accel")


def _limits(name: str, value, m: int) -> np.ndarray:
    """A limit given as a scalar ``s`` ([-s, s] on both axes) or as (m, 2, 2) → (m, 2, 2)."""
    arr = finite_array(name, value)
    if arr.ndim == 0:
        s = float(arr)
        if s <= 0:
            raise ValueError(f"{name}: a scalar limit s means [-s, s] and must be > 0, got {s}")
        out = np.empty((m, 2, 2))
        out[..., 0], out[..., 1] = -s, s
        return out
    arr = finite_array(name, arr, (m, 2, 2))
    bad = np.argwhere(arr[..., 0] > arr[..., 1])
    if bad.size:
        i, a = bad[0]
        raise ValueError(
            f"{name}: lower bound above upper bound for camera {i}, axis {('phi', 'theta')[a]} "
            f"({arr[i, a, 0]} > {arr[i, a, 1]})"
        )
    return arr.copy()


@dataclass(frozen=True, init=False)
class CameraRig:
    """m pan/tilt cameras: where they are, how they are mounted, what they see, how they move.

    Parameters
    ----------
    positions : (m, 3) array
        Camera positions in the global frame (y up), in world length units.
    mount : (m, 2) array
        Mount orientation ``(c_phi, c_theta)`` = (elevation, azimuth) in radians; the camera
        points at ``(c_phi + phi, c_theta + theta)``.
    fov : (2,) or (m, 2) array
        Full field-of-view angles ``(nu_phi, nu_theta)`` in radians, each in (0, 2π].
    angle_limits, rate_limits, accel_limits : float or (m, 2, 2) array
        Bounds on the offsets (rad), rates (rad/unit time) and accelerations (rad/unit time²):
        a scalar ``s`` means ``[-s, s]`` on both axes; an array holds
        ``[[phi_lo, phi_hi], [theta_lo, theta_hi]]`` per camera. Rate and acceleration bounds
        must contain 0 (a camera must be able to hold still).
    """

    positions: np.ndarray
    mount: np.ndarray
    fov: np.ndarray
    angle_limits: np.ndarray
    rate_limits: np.ndarray
    accel_limits: np.ndarray

    def __init__(self, positions, mount, fov, angle_limits, rate_limits, accel_limits):
        pos = finite_array("positions", positions, (None, 3))
        m = pos.shape[0]
        if m == 0:
            raise ValueError("positions: need at least one camera, got shape (0, 3)")
        mnt = finite_array("mount", mount, (m, 2))
        fv = finite_array("fov", fov)
        if fv.shape == (2,):
            fv = np.broadcast_to(fv, (m, 2))
        fv = finite_array("fov", fv, (m, 2)).copy()
        if np.any(fv <= 0) or np.any(fv > 2 * np.pi):
            raise ValueError(f"fov: full angles must lie in (0, 2π], got {fv.tolist()}")
        lims = {}
        for name, value in (
            ("angle_limits", angle_limits),
            ("rate_limits", rate_limits),
            ("accel_limits", accel_limits),
        ):
            lims[name] = _limits(name, value, m)
        for name in ("rate_limits", "accel_limits"):
            lo, hi = lims[name][..., 0], lims[name][..., 1]
            if np.any(lo > 0) or np.any(hi < 0):
                raise ValueError(f"{name}: every interval must contain 0 so that a camera can hold still")
        for attr, value in (("positions", pos.copy()), ("mount", mnt.copy()), ("fov", fv), *lims.items()):
            value.setflags(write=False)
            object.__setattr__(self, attr, value)

    @property
    def m(self) -> int:
        """Number of cameras."""
        return self.positions.shape[0]

    @property
    def bounds(self) -> np.ndarray:
        """(m, 3, 2, 2) bounds: quantity (angle, rate, accel) × axis (phi, theta) × (lower, upper)."""
        return np.stack([self.angle_limits, self.rate_limits, self.accel_limits], axis=1)

    def camera_positions(self, p: int, camera_positions=None) -> np.ndarray:
        """(m, p, 3) camera positions over p steps: the rig's fixed positions, or a known path."""
        if camera_positions is None:
            return np.ascontiguousarray(np.broadcast_to(self.positions[:, None, :], (self.m, p, 3)))
        return finite_array("camera_positions", camera_positions, (self.m, p, 3))

    def check_state(self, state: CameraState) -> None:
        """Raise ``ValueError`` if ``state`` does not fit this rig or lies outside its bounds."""
        if not isinstance(state, CameraState):
            raise ValueError(f"state: expected a CameraState, got {type(state).__name__}")
        if state.m != self.m:
            raise ValueError(f"state: has {state.m} cameras, the rig has {self.m}")
        b = self.bounds
        for q, name in enumerate(QUANTITIES):
            v = state.stacked()[:, q, :]
            lo, hi = b[:, q, :, 0], b[:, q, :, 1]
            bad = np.argwhere((v < lo) | (v > hi))
            if bad.size:
                i, a = bad[0]
                raise ValueError(
                    f"state: initial {name} of camera {i}, axis {('phi', 'theta')[a]} is {v[i, a]}, "
                    f"outside its bounds [{lo[i, a]}, {hi[i, a]}]"
                )


@dataclass(frozen=True, init=False)
class CameraState:
    """The current pan/tilt state of m cameras.

    Attributes
    ----------
    angles, rates, accels : (m, 2) arrays
        Offsets ``(phi, theta)`` from the mount (rad), their rates and accelerations.
    """

    angles: np.ndarray
    rates: np.ndarray
    accels: np.ndarray

    def __init__(self, angles, rates, accels):
        a = finite_array("angles", angles, (None, 2))
        m = a.shape[0]
        for attr, value in (
            ("angles", a),
            ("rates", finite_array("rates", rates, (m, 2))),
            ("accels", finite_array("accels", accels, (m, 2))),
        ):
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, attr, value)

    @classmethod
    def zeros(cls, m: int) -> CameraState:
        """m cameras at rest at their mount orientation."""
        z = np.zeros((m, 2))
        return cls(z, z, z)

    @property
    def m(self) -> int:
        return self.angles.shape[0]

    def stacked(self) -> np.ndarray:
        """(m, 3, 2): quantity (angle, rate, accel) × axis, the layout of the MILP's step 0."""
        return np.stack([self.angles, self.rates, self.accels], axis=1)
