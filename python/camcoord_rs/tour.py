"""A tour of the cameras across planning cycles (``rust/src/tour.rs`` and its NumPy twin).

One cycle sees p steps, so an object that falls due after them (its forecast λ_max passes
:data:`TOUR_DUE`) but that only a camera leaving now reaches in time is invisible to its
objective. Before every improved-mode cycle the cameras' next :data:`TOUR_STEPS` steps are
scheduled as one tour (:func:`tour_arrivals`), and the objects it reaches within the plan's
horizon shortly before they fall due weigh ``ImprovedPolicy.tour_boost`` times more in that
cycle (:func:`tour_boosted`); the cycle's own search still places every look.
"""

from __future__ import annotations

import numpy as np

from . import _core
from ._numpy import tour as _np_tour
from ._validate import backend_name, finite_array, positive_int, positive_scalar, step_duration
from .geometry import local_angles
from .rig import CameraRig, CameraState

#: Steps the tour covers ...
TOUR_STEPS = 100
#: ... an object falling due when its forecast λ_max (length²) passes this ...
TOUR_DUE = 10.0
#: ... and boosted when the tour reaches it with at most this many steps to spare.
TOUR_SLACK = 10.0

#: A tour's slew ends within this fraction of its object's half view (per axis): the object is in
#: view there, with room left for the look search to place it.
TOUR_TOLERANCE = 0.5
#: Or-opt passes of the tour's search over the objects (a third rarely moves one).
TOUR_SWEEPS = 2


def tour_arrivals(
    rig: CameraRig, state: CameraState, angles, due, todo, dt: float, sweeps: int = TOUR_SWEEPS, backend: str = "rust"
) -> np.ndarray:
    """A tour of the cameras over the next T steps: when it reaches each object.

    The objects in ``todo`` are taken in the order they fall due, each by the camera that reaches
    it first, its angles taken where the camera will meet it; a slew is timed per axis from the
    camera's current rates at full speed through the object (a camera need not stop to see an
    object for one step), to within :data:`TOUR_TOLERANCE` of the half view, the slower axis
    deciding. ``sweeps`` passes of an or-opt search then move one object at a time to the place,
    in any camera's sequence, that lowers the summed lateness (steps past due) most.

    Parameters
    ----------
    rig : CameraRig
    state : CameraState
        Where the cameras are now (the tour starts at step 0 from its angles and rates).
    angles : (m, n, T, 2) array
        Every object's local angles from every camera over the tour's steps (rad; azimuth
        unwrapped against ``state``, as :func:`~camcoord_rs.local_angles` with ``theta0`` gives).
    due : (n,) int array
        The step each object falls due (T or more: not within the tour).
    todo : (n,) bool array
        The objects the tour visits.
    dt : float
        Step length (s).
    sweeps : int >= 0
        Or-opt passes (0: the deadline order only).
    backend : {"rust", "numpy"}
        ``rust/src/tour.rs`` or its Python twin; both return the same tour.

    Returns
    -------
    (n,) int64 array
        The step at which the tour reaches each object, −1 where it does not (not in ``todo``,
        or left over once every camera's sequence runs past the tour).
    """
    backend_name(backend)
    m = rig.m
    a = finite_array("angles", angles, (m, None, None, 2)).astype(np.float64)
    n, steps = a.shape[1], a.shape[2]
    if steps < 1:
        raise ValueError("angles: the tour needs at least one step")
    due = np.asarray(due)
    if due.shape != (n,) or not np.issubdtype(due.dtype, np.integer):
        raise ValueError(f"due: expected an int array of shape ({n},), got {due.dtype} {due.shape}")
    todo = np.asarray(todo)
    if todo.shape != (n,) or todo.dtype != bool:
        raise ValueError(f"todo: expected a bool array of shape ({n},), got {todo.dtype} {todo.shape}")
    rig.check_state(state)
    dt = step_duration(dt)
    sweeps = positive_int("sweeps", sweeps, minimum=0)
    # the largest rate and acceleration usable in either direction, per camera and axis
    rate = np.minimum(-rig.rate_limits[..., 0], rig.rate_limits[..., 1])
    acc = np.minimum(-rig.accel_limits[..., 0], rig.accel_limits[..., 1])
    for name, lim in (("rate_limits", rate), ("accel_limits", acc)):
        if not np.all(np.isfinite(lim) & (lim > 0)):
            raise ValueError(
                f"rig.{name}: the tour needs finite limits on both sides of 0 on every axis, "
                f"got {getattr(rig, name).tolist()}"
            )
    tol = TOUR_TOLERANCE * 0.5 * np.asarray(rig.fov, dtype=np.float64)
    args = (
        a,
        due.astype(np.int64),
        todo,
        np.asarray(state.angles, dtype=np.float64),
        np.asarray(state.rates, dtype=np.float64),
        rate,
        acc,
        tol,
        dt,
        sweeps,
    )
    if backend == "rust":
        return _core.tour_arrivals(*args)
    return _np_tour.tour_arrivals(*args)


def tour_boosted(
    rig: CameraRig,
    state: CameraState,
    positions,
    lam,
    searched,
    window: int,
    dt: float,
    due_level: float = TOUR_DUE,
    slack: float = TOUR_SLACK,
    backend: str = "rust",
) -> np.ndarray:
    """(n,) bool: the objects whose weights ``ImprovedPolicy.tour_boost`` multiplies this cycle.

    An object falls due at the first step its forecast λ_max passes ``due_level``; the objects
    searched this cycle (``searched``, their looks go to the search) and those already past due
    (the search and the sweeps look for them) are left out of the tour (:func:`tour_arrivals`);
    boosted are those it reaches within ``window`` steps (the plan's horizon) with at most
    ``slack`` steps to spare before they fall due: what the one-cycle objective cannot see, an
    object due after the horizon that only a camera leaving now reaches in time.

    Parameters
    ----------
    rig : CameraRig
    state : CameraState
    positions : (n, T, 3) array
        The objects' forecast (or true) positions over the tour's T steps (:data:`TOUR_STEPS` in
        the receding horizon), step 0 now (world units).
    lam : (n, T) array
        λ_max of their forecast position covariances (length²).
    searched : (L,) int array
        Objects searched this cycle (:attr:`~camcoord_rs.targets.SearchTargets.searched`).
    window : int >= 1
        Steps of the plan (its horizon).
    dt : float
    due_level : float > 0
        λ_max (length²) at which an object falls due.
    slack : float >= 0
        Steps to spare at most (inf: every object the tour reaches within the window).
    backend : {"rust", "numpy"}
    """
    backend_name(backend)
    pos = finite_array("positions", positions, (None, None, 3))
    n, steps = pos.shape[:2]
    lam = finite_array("lam", lam, (n, steps))
    window = positive_int("window", window)
    due_level = positive_scalar("due_level", due_level)
    if not slack >= 0:
        raise ValueError(f"slack: must be >= 0 (inf: every object the tour reaches), got {slack}")
    searched = np.asarray(searched)
    if searched.ndim != 1 or (
        searched.size and (not np.issubdtype(searched.dtype, np.integer) or searched.min() < 0 or searched.max() >= n)
    ):
        raise ValueError(f"searched: expected a 1-d int array of object indices in [0, {n}), got {searched!r}")
    over = lam > due_level
    due = np.where(over.any(axis=1), np.argmax(over, axis=1), steps)
    todo = ~over[:, 0]
    todo[searched.astype(np.int64)] = False
    angles = local_angles(rig, pos, backend=backend, theta0=state.angles[:, 1])
    reach = tour_arrivals(rig, state, angles, due, todo, dt, backend=backend)
    return (reach >= 0) & (reach < window) & (due - reach <= slack)
