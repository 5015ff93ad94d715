"""NumPy twin of ``rust/src/milp.rs``: the MILP of docs/method.md §5 as CSC arrays.

Built independently of the Rust one-pass assembly: every block of the matrix is written
as (row, col, value) triplets over index grids, then sorted column-major into CSC.
"""

from __future__ import annotations

import numpy as np

from ..layout import MilpLayout


def big_m(o, x_lo, x_hi, half_fov):
    """Per-row big-M slack (see ``milp::big_m``): tight for [x_lo, x_hi], floored at ν/2."""
    return np.maximum(o - x_lo - half_fov, half_fov), np.maximum(x_hi - o - half_fov, half_fov)


def reachable_angles(bounds, initial, dt: float, p: int) -> np.ndarray:
    """Outer bounds (m, 2, p, 2) of the reachable angles (see ``milp::reachable_angles``).

    The recursion runs over the p steps (it is sequential in time), vectorised over cameras,
    axes and both directions, with the Rust kernel's arithmetic.
    """
    m = bounds.shape[0]
    out = np.empty((m, 2, p, 2))
    direction = np.array([-1.0, 1.0])  # side 0: minimise, side 1: maximise
    x_lim = direction * bounds[:, 0, :, :]  # (m, 2 axes, 2 sides)
    v_lim = direction * bounds[:, 1, :, :]
    a_lim = direction * bounds[:, 2, :, :]
    x = direction * initial[:, 0, :, None]
    v = direction * initial[:, 1, :, None]
    a0 = direction * initial[:, 2, :, None]
    out[:, :, 0, :] = initial[:, 0, :, None]
    for k in range(1, p):
        a = a0 if k == 1 else np.minimum(a_lim, (v_lim - v) / dt)
        x = np.minimum(x + dt * v + 0.5 * dt * dt * a, x_lim)
        v = np.minimum(v + dt * a, v_lim)
        out[:, :, k, :] = direction * x
    return out


#: Smallest half view (rad) a look may be planned with (``milp::MIN_HALF_VIEW``).
MIN_HALF_VIEW = 1e-6


def build(
    angles,
    viewable,
    weights,
    fov,
    bounds,
    initial,
    dt: float,
    fov_margin: float,
    reach=None,
    look_margin=None,
    terminal=None,
) -> dict:
    """Arrays of the model; inputs as in ``milp::MilpInput`` (angles already unwrapped);
    ``reach`` (m, 2, p, 2) tightens the angle bounds, big-M and b's as in Rust; ``look_margin``
    (m, n, p, 2) shrinks each look's view further, per axis; ``terminal`` (r, 5) rows on the last
    step's angle and rate come after the layout's rows."""
    m, n, p = viewable.shape
    lay = MilpLayout(m, n, p)
    inf = np.inf

    # --- column bounds, costs, integrality
    col_lower = np.zeros(lay.num_col)
    col_upper = np.zeros(lay.num_col)
    col_cost = np.zeros(lay.num_col)
    integrality = np.zeros(lay.num_col, dtype=np.int32)
    i, axis, q, k = np.ix_(np.arange(m), np.arange(2), np.arange(3), np.arange(p))
    c = lay.cont(i, axis, q, k)  # (m, 2, 3, p)
    lo = np.broadcast_to(np.transpose(bounds[..., 0], (0, 2, 1))[..., None], c.shape).copy()
    hi = np.broadcast_to(np.transpose(bounds[..., 1], (0, 2, 1))[..., None], c.shape).copy()
    init = np.transpose(initial, (0, 2, 1))  # (m, 2, 3)
    lo[..., 0] = init
    hi[..., 0] = init
    if reach is not None:
        lo[:, :, 0, :] = reach[..., 0]
        hi[:, :, 0, :] = reach[..., 1]
    col_lower[c] = lo
    col_upper[c] = hi

    ib, jb, kb = np.ix_(np.arange(m), np.arange(n), np.arange(p))
    cb = lay.b(ib, jb, kb)
    integrality[cb] = 1
    jt, kt = np.ix_(np.arange(n), np.arange(p))
    ct = lay.bt(jt, kt)
    integrality[ct] = 1
    col_upper[ct] = 1.0
    col_cost[ct] = weights

    rows, cols, vals = [], [], []

    def add(r, cidx, v):
        r, cidx, v = np.broadcast_arrays(r, cidx, v)
        rows.append(r.ravel())
        cols.append(cidx.ravel())
        vals.append(v.ravel().astype(np.float64))

    # --- field-of-view rows
    row_lower = np.full(lay.num_row, -inf)
    row_upper = np.zeros(lay.num_row)
    i4, j4, k4, a4 = np.ix_(np.arange(m), np.arange(n), np.arange(p), np.arange(2))
    o = angles  # (m, n, p, 2)
    x_col = lay.cont(i4, a4, 0, k4)  # (m, 1, p, 2)
    x_col = np.broadcast_to(x_col, o.shape)
    shrunk = 0.5 * fov[:, None, None, :] - fov_margin
    if look_margin is not None:
        shrunk = shrunk - look_margin
    shrunk = np.broadcast_to(shrunk, o.shape)
    half = np.maximum(shrunk, MIN_HALF_VIEW)
    x_lo, x_hi = col_lower[x_col], col_upper[x_col]
    m_above, m_below = big_m(o, x_lo, x_hi, half)
    possible = viewable
    if reach is not None or look_margin is not None:
        # a view shrunk to nothing admits no look; with reach, some reachable angle must see it
        possible = viewable & np.all((o - x_hi <= half) & (x_lo - o <= half) & (shrunk > MIN_HALF_VIEW), axis=-1)
    col_upper[cb] = possible.astype(np.float64)
    r0 = lay.fov_row(i4, j4, k4, a4, 0)
    r1 = lay.fov_row(i4, j4, k4, a4, 1)
    b_col = np.broadcast_to(lay.b(i4, j4, k4), o.shape)
    add(r0, x_col, -1.0)
    add(r1, x_col, 1.0)
    add(r0, b_col, m_above)
    add(r1, b_col, m_below)
    row_upper[np.broadcast_to(r0, o.shape)] = half + m_above - o
    row_upper[np.broadcast_to(r1, o.shape)] = half + m_below + o

    # --- (27) coupling and (40) once per cycle
    add(lay.couple_row(jb, kb), cb, -1.0)
    add(lay.couple_row(jt, kt), ct, 1.0)
    add(lay.once_row(jt), ct, 1.0)
    row_upper[lay.once_row(np.arange(n))] = 1.0

    # --- dynamics (1)-(4): x[k+1] - x[k] - dt v[k] - dt²/2 a[k] = 0, v[k+1] - v[k] - dt a[k] = 0
    if p > 1:
        i3, a3, k3 = np.ix_(np.arange(m), np.arange(2), np.arange(p - 1))
        pos_eq, rate_eq = lay.dyn_row(i3, a3, k3, 0), lay.dyn_row(i3, a3, k3, 1)
        add(pos_eq, lay.cont(i3, a3, 0, k3 + 1), 1.0)
        add(pos_eq, lay.cont(i3, a3, 0, k3), -1.0)
        add(pos_eq, lay.cont(i3, a3, 1, k3), -dt)
        add(pos_eq, lay.cont(i3, a3, 2, k3), -0.5 * dt * dt)
        add(rate_eq, lay.cont(i3, a3, 1, k3 + 1), 1.0)
        add(rate_eq, lay.cont(i3, a3, 1, k3), -1.0)
        add(rate_eq, lay.cont(i3, a3, 2, k3), -dt)
        dyn_rows = np.concatenate([pos_eq.ravel(), rate_eq.ravel()])
        row_lower[dyn_rows] = 0.0
        row_upper[dyn_rows] = 0.0

    num_row = lay.num_row
    # --- terminal rows cx·x + cv·v <= b on the last step (``milp::MilpInput::terminal``)
    if terminal is not None and len(terminal):
        t = np.asarray(terminal, dtype=np.float64)
        ti, ta = t[:, 0].astype(np.int64), t[:, 1].astype(np.int64)
        tr = num_row + np.arange(len(t))
        for quantity, coef in ((0, t[:, 2]), (1, t[:, 3])):
            nz = coef != 0
            add(tr[nz], lay.cont(ti[nz], ta[nz], quantity, p - 1), coef[nz])
        num_row += len(t)
        row_lower = np.concatenate([row_lower, np.full(len(t), -inf)])
        row_upper = np.concatenate([row_upper, t[:, 4]])
    r = np.concatenate(rows).astype(np.int64)
    cidx = np.concatenate(cols).astype(np.int64)
    v = np.concatenate(vals)
    order = np.lexsort((r, cidx))
    a_start = np.zeros(lay.num_col + 1, dtype=np.int32)
    np.cumsum(np.bincount(cidx, minlength=lay.num_col), out=a_start[1:])
    return dict(
        angles=angles,
        viewable=viewable,
        num_col=lay.num_col,
        num_row=num_row,
        col_cost=col_cost,
        col_lower=col_lower,
        col_upper=col_upper,
        integrality=integrality,
        row_lower=row_lower,
        row_upper=row_upper,
        a_start=a_start,
        a_index=r[order].astype(np.int32),
        a_value=v[order],
    )
