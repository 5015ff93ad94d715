"""The MILP of one planning cycle as HiGHS-ready CSC arrays: :class:`MilpModel`, :func:`build_milp`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import _core
from ._numpy import geometry as _np_geometry
from ._numpy import milp as _np_milp
from ._validate import (
    backend_name,
    check_request,
    finite_array,
    look_margins,
    nonnegative_scalar,
    positive_int,
    positive_scalar,
    positive_weights,
    step_duration,
)
from .geometry import _objects
from .kinematics import braking_set_rows
from .layout import MilpLayout
from .rig import CameraRig, CameraState

#: Default inner margin (rad) of planned looks; see :func:`build_milp`.
DEFAULT_FOV_MARGIN = 1e-6


def look_half_views(fov, fov_margin: float, look_margin, m: int, n: int, p: int) -> np.ndarray:
    """(m, n, p, 2) half widths of the view each planned look must keep its object within:
    ν/2 − ``fov_margin`` − the look's own margin (``look_margin`` as in :func:`build_milp`)."""
    half = np.broadcast_to(0.5 * np.asarray(fov, dtype=np.float64)[:, None, None, :] - fov_margin, (m, n, p, 2))
    lm = look_margins(look_margin, m, n, p)
    return np.ascontiguousarray(half if lm is None else half - lm)


@dataclass(frozen=True)
class MilpModel:
    """One planning cycle's MILP (maximisation) in HiGHS's column-wise layout.

    Attributes
    ----------
    num_col, num_row : int
        6mp + (m+1)np columns; 4mnp + np + n + 4m(p-1) rows.
    col_cost : (num_col,) float64
        Objective coefficients: the weights on the b̃ columns, 0 elsewhere.
    col_lower, col_upper : (num_col,) float64
        Column bounds; step 0 of every camera quantity is fixed to the current state.
    integrality : (num_col,) int32
        1 for the binaries b, b̃, 0 for the continuous camera variables.
    row_lower, row_upper : (num_row,) float64
        Row bounds (-inf where one-sided).
    a_start : (num_col + 1,) int32; a_index : (nnz,) int32; a_value : (nnz,) float64
        CSC matrix; row indices increase within each column.
    layout : MilpLayout
        Index arithmetic of the columns and rows.
    angles : (m, n, p, 2) float64
        The local angles the field-of-view rows use (azimuth unwrapped near the current one).
    viewable : (m, n, p) bool
        False where an object sits exactly at a camera.
    braking_set : (r, 5) float64
        The braking set as rows on one step's angle and rate
        (:func:`~camcoord_rs.kinematics.braking_set_rows`): every plan ends inside it.
    braking_rows : int
        Rows after the layout's that keep the model's last step in that set (0 in the paper's
        model as written, whose plans are braked into it afterwards).
    """

    num_col: int
    num_row: int
    col_cost: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integrality: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    a_start: np.ndarray
    a_index: np.ndarray
    a_value: np.ndarray
    layout: MilpLayout
    angles: np.ndarray
    viewable: np.ndarray
    braking_set: np.ndarray
    braking_rows: int = 0

    @property
    def num_nz(self) -> int:
        return int(self.a_value.shape[0])

    def to_highs(self, minimize: bool = False):
        """A fresh quiet ``highspy.Highs`` holding this model, handed over in one ``passModel``
        call. With ``minimize`` the equivalent minimisation (costs negated) is passed."""
        import highspy

        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        sense = highspy.ObjSense.kMinimize if minimize else highspy.ObjSense.kMaximize
        status = h.passModel(
            self.num_col,
            self.num_row,
            self.num_nz,
            int(highspy.MatrixFormat.kColwise),
            int(sense),
            0.0,
            -self.col_cost if minimize else self.col_cost,
            self.col_lower,
            self.col_upper,
            self.row_lower,
            self.row_upper,
            self.a_start,
            self.a_index,
            self.a_value,
            self.integrality,
        )
        if status == highspy.HighsStatus.kError:
            raise RuntimeError("HiGHS rejected the model in passModel")
        return h

    def solution_from_trajectory(
        self, angles, rates, accels, weights, fov, fov_margin: float, look_margin=None
    ) -> np.ndarray:
        """A full column vector for a camera trajectory (each (m, p, 2)): the continuous values,
        every b that the trajectory's geometry allows (|ε| ≤ ν/2 − margin on this model's
        angles), and b̃ = 1 at each object's best-weighted seen step (the first of equal ones),
        the look (40) pays. Feasible for the model whenever the trajectory is
        kinematically valid and inside the column bounds."""
        lay = self.layout
        m, n, p = lay.m, lay.n, lay.p
        x = np.zeros(self.num_col)
        i, a, k = np.ix_(np.arange(m), np.arange(2), np.arange(p))
        for q, values in enumerate((angles, rates, accels)):
            x[lay.cont(i, a, q, k)] = np.transpose(values, (0, 2, 1))
        half = look_half_views(fov, fov_margin, look_margin, m, n, p)
        eps = np.abs(self.angles - angles[:, None, :, :])
        b = np.all(eps <= half, axis=-1) & (self.col_upper[lay.b_all] > 0)
        x[lay.b_all] = b
        seen = b.any(axis=0)  # (n, p)
        if n:
            paid = np.where(seen, weights, -np.inf)
            best = np.argmax(paid, axis=1)
            keep = paid[np.arange(n), best] > 0
            x[lay.bt(np.arange(n)[keep], best[keep])] = 1.0
        return x

    def restricted(self, camera_angles, radius: float) -> MilpModel:
        """A copy in which only looks near a camera path stay free: b(i, j, k) is fixed to 0 unless
        the object's angles at step k lie within ``radius`` (rad, both axes, in this model's
        unwrapped angles) of ``camera_angles`` (m, p, 2). Every solution of the copy is a solution
        of this model (a neighbourhood of the path, for large-neighbourhood search)."""
        lay = self.layout
        path = finite_array("camera_angles", camera_angles, (lay.m, lay.p, 2))
        radius = positive_scalar("radius", radius)
        cols = lay.b_all
        near = np.all(np.abs(self.angles - path[:, None, :, :]) <= radius, axis=-1)
        upper = self.col_upper.copy()
        upper[cols] = np.where(near, upper[cols], 0.0)
        return replace(self, col_upper=upper)

    def trivial_bound(self, weights) -> float:
        """An upper bound on this model's optimum: every object is paid its best weight among the
        steps some camera may look at it."""
        lay = self.layout
        w = positive_weights(weights, lay.n, lay.p)
        if lay.n == 0:
            return 0.0
        best = np.where((self.col_upper[lay.b_all] > 0).any(axis=0), w, -np.inf).max(axis=1)
        return float(best[best > 0].sum())

    def write_mps(self, path, minimize: bool = False) -> Path:
        """Write the model as free MPS for other solvers and return the path. Columns are named
        ``c<index>`` and rows ``r<index>`` in :attr:`layout` order. MPS readers that do not know
        the OBJSENSE section (GLPK) want ``minimize=True``: the same model with costs negated."""
        path = Path(path)
        self.to_highs(minimize=minimize).writeModel(str(path))
        return path


def check_model_size(m: int, n: int, p: int, margins: bool = False) -> None:
    """Refuse a model of m cameras, n objects and p steps that would overflow its int32 indices or
    take more than a sane share of the machine's memory (``_validate.check_request``), before
    anything is allocated. The estimate counts the model's arrays twice (HiGHS copies them when
    it takes the model) and the local angles, view flags and margins."""
    lay = MilpLayout(m, n, p)
    nnz = 9 * m * n * p + 14 * m * max(p - 1, 0) + 2 * n * p
    mnp = m * n * p
    estimate = 2 * (12 * nnz + 28 * lay.num_col + 16 * lay.num_row) + 17 * mnp + (16 * mnp if margins else 0)
    check_request("build_milp", f"{m} cameras × {n} objects × {p} steps", estimate, max(nnz, lay.num_row))


def build_milp(
    rig: CameraRig,
    state: CameraState,
    objects,
    weights,
    dt,
    backend: str = "rust",
    camera_positions=None,
    fov_margin: float = DEFAULT_FOV_MARGIN,
    tighten: bool = True,
    look_margin=None,
) -> MilpModel:
    """Assemble the MILP of one planning cycle (docs/method.md §5).

    Parameters
    ----------
    rig : CameraRig
    state : CameraState
        Current camera state (step k = 1 of the plan, fixed); must lie inside the rig's bounds.
    objects : (n, p, 3) array
        Predicted object positions over the p planning steps.
    weights : (n, p) array
        Observation weights w⁽ʲ⁾[k] > 0 (e.g. :func:`paper_weights`).
    dt : float
        Step length Δt > 0.
    backend : {"rust", "numpy"}
    camera_positions : (m, p, 3) array, optional
        Camera positions per step for cameras on a known path.
    fov_margin : float
        Planned looks keep ``|ε| <= ν/2 - fov_margin`` (rad). The default 1e-6 only absorbs
        the solver's feasibility tolerance, so that every planned look is a real one.
    tighten : bool
        Use what the cameras can reach (:func:`reachable_angles`): the angle columns' bounds and
        the big-M of every field-of-view row come from the reachable range of that step, and
        every b whose object no reachable angle can see is fixed to 0; rows keep the last step in
        the braking set (:mod:`camcoord_rs.kinematics`), so that the next cycle always has a valid
        plan. The optimum is the paper's model's (``tighten=False``, as written) among the plans
        that end in the braking set; the LP relaxation is much tighter.
    look_margin : (m, n, p) or (m, n, p, 2) array, optional
        A further margin (rad, ≥ 0) per look, the same on both axes or one per axis (phi,
        theta), e.g. the object's predicted angular uncertainty seen from that camera: planned
        looks then keep the object that far inside the view.
        Looks whose view shrinks to nothing are fixed to 0.
    Returns
    -------
    MilpModel
    """
    backend_name(backend)
    if not isinstance(rig, CameraRig):
        raise ValueError(f"rig: expected a CameraRig, got {type(rig).__name__}")
    rig.check_state(state)
    shape = np.shape(objects)
    if len(shape) == 3:  # sizes first: nothing large is read or allocated for a request refused
        check_model_size(rig.m, shape[0], shape[1], look_margin is not None)
    obj = _objects(objects)
    n, p = obj.shape[:2]
    if p < 1:
        raise ValueError("objects: need at least one planning step, got p = 0")
    w = positive_weights(weights, n, p)
    dt = step_duration(dt)
    cams = rig.camera_positions(p, camera_positions)
    fov_margin = nonnegative_scalar("fov_margin", fov_margin)
    if not fov_margin < 0.5 * rig.fov.min():
        raise ValueError(
            f"fov_margin: must lie in [0, {0.5 * rig.fov.min()}) (half the smallest view), got {fov_margin}"
        )
    initial = state.stacked()
    lm = look_margins(look_margin, rig.m, n, p)
    braking = braking_set_rows(rig, dt)
    terminal = braking if tighten and p > 1 else np.zeros((0, 5))
    if backend == "rust":
        arrays = _core.build_milp(
            cams, rig.mount, rig.fov, rig.bounds, initial, obj, w, dt, fov_margin, bool(tighten), lm, terminal
        )
    else:
        angles, viewable = _np_geometry.local_angles(cams, rig.mount, obj)
        angles = _np_geometry.unwrap_azimuth(angles, state.angles[:, 1])
        reach = _np_milp.reachable_angles(rig.bounds, initial, dt, p) if tighten else None
        arrays = _np_milp.build(angles, viewable, w, rig.fov, rig.bounds, initial, dt, fov_margin, reach, lm, terminal)
    return MilpModel(layout=MilpLayout(rig.m, n, p), braking_set=braking, braking_rows=len(terminal), **arrays)


def reachable_angles(rig: CameraRig, state: CameraState, p: int, dt, backend: str = "rust") -> np.ndarray:
    """Outer bounds of the angles each camera can reach, per axis and step: (m, 2, p, 2) [lo, hi].

    From the current state, under the rig's rate and acceleration limits (accelerating as hard as
    allowed toward one side maximises both rate and angle at every later step), clamped to the
    angle bounds. Step 0 is the current angle; no kinematically valid plan leaves these ranges.
    """
    backend_name(backend)
    rig.check_state(state)
    dt = step_duration(dt)
    p = positive_int("p", p)
    if backend == "rust":
        return _core.reachable_angles(rig.bounds, state.stacked(), dt, p)
    return _np_milp.reachable_angles(rig.bounds, state.stacked(), dt, p)
