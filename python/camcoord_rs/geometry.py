"""Objects in each camera's local angles (docs/method.md §3): :func:`local_angles`, :func:`unwrap_azimuth`."""

from __future__ import annotations

import numpy as np

from . import _core
from ._numpy import geometry as _np_geometry
from ._validate import backend_name, check_request, finite_array
from .rig import CameraRig


def _objects(objects) -> np.ndarray:
    return finite_array("objects", objects, (None, None, 3))


def local_angles_and_mask(rig: CameraRig, objects, backend: str = "rust", camera_positions=None, theta0=None):
    """Local angles (m, n, p, 2) and the (m, n, p) mask of viewable pairs; see :func:`local_angles`.

    A pair is not viewable where the object sits exactly at the camera; its angles are
    finite (those of the zero direction).
    """
    backend_name(backend)
    shape = np.shape(objects)
    if len(shape) == 3:  # sizes first: nothing large is read or allocated for a request refused
        check_request(
            "local_angles",
            f"{rig.m} cameras × {shape[0]} objects × {shape[1]} steps",
            17.0 * rig.m * shape[0] * shape[1],
        )
    obj = _objects(objects)
    cams = rig.camera_positions(obj.shape[1], camera_positions)
    t0 = None if theta0 is None else finite_array("theta0", theta0, (rig.m,))
    if backend == "rust":
        return _core.local_angles(cams, rig.mount, obj, t0)
    angles, viewable = _np_geometry.local_angles(cams, rig.mount, obj)
    return (angles if t0 is None else _np_geometry.unwrap_azimuth(angles, t0)), viewable


def local_angles(rig: CameraRig, objects, backend: str = "rust", camera_positions=None, theta0=None) -> np.ndarray:
    """Each object's position in each camera's local angles, eqs. (31)–(35).

    Parameters
    ----------
    rig : CameraRig
    objects : (n, p, 3) array
        Object positions over p steps, global frame.
    backend : {"rust", "numpy"}
    camera_positions : (m, p, 3) array, optional
        Camera positions per step, for cameras on a known path (default: ``rig.positions``).
    theta0 : (m,) array, optional
        Current azimuth offsets: when given, the azimuths come unwrapped against them in the
        same pass, as :func:`unwrap_azimuth` would.

    Returns
    -------
    (m, n, p, 2) array
        ``(o_phi, o_theta)`` in radians relative to each camera's mount; without ``theta0`` the
        azimuth lies in (-π, π] − c_theta (see :func:`unwrap_azimuth`).
    """
    return local_angles_and_mask(rig, objects, backend, camera_positions, theta0)[0]


def unwrap_azimuth(angles, theta0, backend: str = "rust") -> np.ndarray:
    """Azimuths made continuous along the steps and shifted near the cameras' current azimuth.

    Parameters
    ----------
    angles : (m, n, p, 2) array
        Local angles from :func:`local_angles`.
    theta0 : (m,) array
        Current azimuth offsets of the cameras (rad).

    Returns
    -------
    (m, n, p, 2) array
        A copy with the azimuth unwrapped (docs/method.md §3 **decision**).
    """
    backend_name(backend)
    ang = finite_array("angles", angles, (None, None, None, 2))
    t0 = finite_array("theta0", theta0, (ang.shape[0],))
    if backend == "rust":
        return _core.unwrap_azimuth(ang, t0)
    return _np_geometry.unwrap_azimuth(ang, t0)


def wrap_angle(x):
    """``x`` wrapped into [-π, π)."""
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def in_view(rig: CameraRig, camera_angles, objects, camera_positions=None) -> np.ndarray:
    """The box test of docs/method.md §4 on actual geometry: is object j inside camera i's view at step k?

    Parameters
    ----------
    camera_angles : (m, p, 2) array
        Pointing offsets ``(phi, theta)`` of every camera at every step.
    objects : (n, p, 3) array
        Object positions.

    Returns
    -------
    (m, n, p) bool array
        ``|o_phi - phi| <= nu_phi/2`` and ``|wrap(o_theta - theta)| <= nu_theta/2``, and the
        object is not at the camera.
    """
    ang, ok = local_angles_and_mask(rig, objects, "numpy", camera_positions)
    cam = finite_array("camera_angles", camera_angles, (rig.m, ang.shape[2], 2))
    return in_view_of_angles(rig, ang, ok, cam)


def in_view_of_angles(rig: CameraRig, object_angles, viewable, camera_angles) -> np.ndarray:
    """The box test of :func:`in_view` on local angles already computed: ``object_angles``
    (m, n, p, 2), wrapped or unwrapped (the azimuth is compared modulo 2π), ``viewable``
    (m, n, p), ``camera_angles`` (m, p, 2)."""
    eps_phi = object_angles[..., 0] - camera_angles[:, None, :, 0]
    eps_theta = wrap_angle(object_angles[..., 1] - camera_angles[:, None, :, 1])
    half = 0.5 * rig.fov
    return viewable & (np.abs(eps_phi) <= half[:, None, None, 0]) & (np.abs(eps_theta) <= half[:, None, None, 1])
