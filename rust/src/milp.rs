//! The MILP of docs/method.md §5 assembled in one pass, column-wise (HiGHS's CSC layout).
//!
//! Column layout (all 0-based, k = 0 is the current, fixed state):
//!
//! * continuous `cont(i, axis, q, k) = ((i·2 + axis)·3 + q)·p + k`, axis 0 = φ, 1 = θ;
//!   q 0 = angle, 1 = rate, 2 = acceleration — 6mp columns;
//! * `b(i, j, k) = 6mp + (i·n + j)·p + k` — mnp binaries "camera i sees object j at k";
//! * `bt(j, k) = 6mp + mnp + j·p + k` — np binaries "some camera sees object j at k".
//!
//! Row layout:
//!
//! * field of view `fov(i, j, k, axis, side) = (((i·n + j)·p + k)·2 + axis)·2 + side` — 4mnp;
//!   side 0 bounds ε = o − x from above, side 1 from below;
//! * coupling (27) `4mnp + j·p + k` — np;
//! * once per cycle (40) `4mnp + np + j` — n;
//! * dynamics `4mnp + np + n + ((i·2 + axis)·(p−1) + k)·2 + eq`, eq 0 = angle, 1 = rate —
//!   4m(p−1).
//!
//! Every column's row indices are strictly increasing, and the number of non-zeros per
//! column is known from the layout, so `a_start` is written before any value.

use rayon::prelude::*;

use crate::alloc::zeroed;
use crate::geometry::{Dims, PARALLEL_MIN_WORK};

/// Quantities of the camera state, in column order.
pub const ANGLE: usize = 0;
pub const RATE: usize = 1;
pub const ACCEL: usize = 2;

/// Index arithmetic of the model; see the module documentation.
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    pub dims: Dims,
}

impl Layout {
    pub fn num_cont(&self) -> usize {
        6 * self.dims.m * self.dims.p
    }
    pub fn num_col(&self) -> usize {
        let Dims { m, n, p } = self.dims;
        6 * m * p + (m + 1) * n * p
    }
    pub fn num_row(&self) -> usize {
        let Dims { m, n, p } = self.dims;
        4 * m * n * p + n * p + n + 4 * m * p.saturating_sub(1)
    }
    /// Non-zeros of the 6mp continuous columns.
    pub fn num_nz_cont(&self) -> usize {
        let Dims { m, n, p } = self.dims;
        2 * m * (2 * n * p + 7 * p.saturating_sub(1))
    }
    pub fn num_nz(&self) -> usize {
        let Dims { m, n, p } = self.dims;
        9 * m * n * p + 14 * m * p.saturating_sub(1) + 2 * n * p
    }
    #[inline]
    pub fn cont(&self, i: usize, axis: usize, q: usize, k: usize) -> usize {
        ((i * 2 + axis) * 3 + q) * self.dims.p + k
    }
    #[inline]
    pub fn b(&self, i: usize, j: usize, k: usize) -> usize {
        let Dims { n, p, .. } = self.dims;
        self.num_cont() + (i * n + j) * p + k
    }
    #[inline]
    pub fn bt(&self, j: usize, k: usize) -> usize {
        let Dims { m, n, p } = self.dims;
        self.num_cont() + m * n * p + j * p + k
    }
    #[inline]
    pub fn fov_row(&self, i: usize, j: usize, k: usize, axis: usize, side: usize) -> usize {
        let Dims { n, p, .. } = self.dims;
        (((i * n + j) * p + k) * 2 + axis) * 2 + side
    }
    #[inline]
    pub fn couple_row(&self, j: usize, k: usize) -> usize {
        let Dims { m, n, p } = self.dims;
        4 * m * n * p + j * p + k
    }
    #[inline]
    pub fn once_row(&self, j: usize) -> usize {
        let Dims { m, n, p } = self.dims;
        4 * m * n * p + n * p + j
    }
    #[inline]
    pub fn dyn_row(&self, i: usize, axis: usize, k: usize, eq: usize) -> usize {
        let Dims { m, n, p } = self.dims;
        4 * m * n * p + n * p + n + ((i * 2 + axis) * (p - 1) + k) * 2 + eq
    }
}

/// Inputs of [`build`]; flat C-ordered slices.
pub struct MilpInput<'a> {
    pub dims: Dims,
    pub dt: f64,
    /// (m, n, p, 2) unwrapped local angles (o_phi, o_theta).
    pub angles: &'a [f64],
    /// (m, n, p) false where the pair cannot be viewed (object at the camera).
    pub viewable: &'a [bool],
    /// (n, p) observation weights w⁽ʲ⁾[k] > 0.
    pub weights: &'a [f64],
    /// (m, 2) full field-of-view angles (ν_φ, ν_θ).
    pub fov: &'a [f64],
    /// Planned looks keep |ε| ≤ ν/2 − margin, so that the solver's feasibility tolerance and
    /// rounding never turn a planned look into one just outside the view (0 ≤ margin < ν/2).
    pub margin: f64,
    /// `Some((m, n, p, 2))` extra margin per look and axis (e.g. the object's predicted
    /// angular uncertainty), added to `margin`; a look whose view shrinks to nothing is
    /// fixed to 0.
    pub look_margin: Option<&'a [f64]>,
    /// (m, 3, 2, 2) bounds: quantity (angle, rate, accel) × axis (φ, θ) × (lower, upper).
    pub bounds: &'a [f64],
    /// (m, 3, 2) current state: quantity × axis.
    pub initial: &'a [f64],
    /// `Some((m, 2, p, 2))` outer bounds [lo, hi] of the angles each camera can reach at each
    /// step ([`reachable_angles`]): they become the angle columns' bounds and the big-M ranges,
    /// and fix to 0 every b whose object lies outside them. `None`: the rig's bounds (the
    /// paper's model as written). Both models have the same optimum.
    pub reach: Option<&'a [f64]>,
    /// (r, 5) rows on the last step's angle and rate, appended after the layout's rows: camera,
    /// axis, angle coefficient, rate coefficient, upper bound (cx·x + cv·v ≤ b). They keep the
    /// plan's end in the braking set (`kinematics.braking_set_rows`); empty for none.
    pub terminal: &'a [f64],
}

/// One row of [`MilpInput::terminal`].
#[derive(Clone, Copy)]
struct TerminalRow {
    camera: usize,
    axis: usize,
    cx: f64,
    cv: f64,
    bound: f64,
}

fn terminal_rows(input: &MilpInput) -> Vec<TerminalRow> {
    input
        .terminal
        .chunks_exact(5)
        .map(|r| TerminalRow {
            camera: r[0] as usize,
            axis: r[1] as usize,
            cx: r[2],
            cv: r[3],
            bound: r[4],
        })
        .collect()
}

/// Outer bounds of the angles camera i can reach on each axis at each step, from its current
/// state under its rate and acceleration limits, clamped to its angle bounds: (m, 2, p, 2).
///
/// Step 1 follows from the fixed current acceleration; from there on, accelerating as hard as
/// allowed toward one side (until the rate limit) maximises both rate and angle at every later
/// step, so no feasible plan leaves [lo, hi]. Clamping each step to the angle bounds keeps the
/// bound valid: a feasible angle never exceeds the bound, nor the clamped value plus the largest
/// feasible move.
pub fn reachable_angles(dims: Dims, dt: f64, bounds: &[f64], initial: &[f64]) -> Vec<f64> {
    let Dims { m, p, .. } = dims;
    let mut out = vec![0.0; m * 2 * p * 2];
    let b = |i: usize, q: usize, axis: usize, hi: usize| bounds[((i * 3 + q) * 2 + axis) * 2 + hi];
    for i in 0..m {
        for axis in 0..2 {
            let (x0, v0, a0) = (
                initial[i * 6 + axis],
                initial[i * 6 + 2 + axis],
                initial[i * 6 + 4 + axis],
            );
            let o = &mut out[(i * 2 + axis) * p * 2..(i * 2 + axis + 1) * p * 2];
            for (side, dir) in [(0usize, -1.0f64), (1, 1.0)] {
                // work in the direction `dir`: maximise dir·x
                let x_lim = dir * b(i, ANGLE, axis, side);
                let v_lim = dir * b(i, RATE, axis, side);
                let a_lim = dir * b(i, ACCEL, axis, side);
                let (mut x, mut v) = (dir * x0, dir * v0);
                o[side] = x0;
                for k in 1..p {
                    let a = if k == 1 {
                        dir * a0
                    } else {
                        a_lim.min((v_lim - v) / dt)
                    };
                    x = (x + dt * v + 0.5 * dt * dt * a).min(x_lim);
                    v = (v + dt * a).min(v_lim);
                    o[2 * k + side] = dir * x;
                }
            }
        }
    }
    out
}

/// The model in HiGHS's column-wise arrays. `a_start` has num_col + 1 entries.
#[derive(Clone, Debug, Default)]
pub struct MilpModel {
    pub num_col: usize,
    pub num_row: usize,
    pub col_cost: Vec<f64>,
    pub col_lower: Vec<f64>,
    pub col_upper: Vec<f64>,
    pub integrality: Vec<i32>,
    pub row_lower: Vec<f64>,
    pub row_upper: Vec<f64>,
    pub a_start: Vec<i32>,
    pub a_index: Vec<i32>,
    pub a_value: Vec<f64>,
}

/// Big-M slack of one field-of-view row: the smallest M' ≥ 0 such that the row
/// `±(o − x) ≤ ν/2 + M'·(1 − b)` holds for every x in `[x_lo, x_hi]` when b = 0
/// (so no feasible plan is cut off), floored at ν/2 so that the matrix never holds
/// entries far below the others in magnitude.
#[inline]
pub fn big_m(o: f64, x_lo: f64, x_hi: f64, half_fov: f64) -> (f64, f64) {
    let above = (o - x_lo - half_fov).max(half_fov);
    let below = (x_hi - o - half_fov).max(half_fov);
    (above, below)
}

/// Smallest half view (rad) a look may be planned with.
pub const MIN_HALF_VIEW: f64 = 1e-6;

/// Half widths (rad, per axis) of the view that look t = (i·n + j)·p + k of camera i must keep
/// its object within — ν/2 − margin − the look's own margin — floored at [`MIN_HALF_VIEW`] so
/// that its rows stay well scaled, and whether the view is still open (a view shrunk to
/// (almost) nothing admits no look).
#[inline]
fn look_half_view(input: &MilpInput, i: usize, t: usize) -> ([f64; 2], bool) {
    let extra = input
        .look_margin
        .map_or([0.0, 0.0], |lm| [lm[2 * t], lm[2 * t + 1]]);
    let shrunk = [
        0.5 * input.fov[2 * i] - input.margin - extra[0],
        0.5 * input.fov[2 * i + 1] - input.margin - extra[1],
    ];
    let open = shrunk[0] > MIN_HALF_VIEW && shrunk[1] > MIN_HALF_VIEW;
    (
        [shrunk[0].max(MIN_HALF_VIEW), shrunk[1].max(MIN_HALF_VIEW)],
        open,
    )
}

/// Minimum number of (camera, object) pairs per parallel task.
const PAIRS_PER_TASK: usize = 32;

/// Assembles the whole MILP (maximisation; `col_cost` holds the weights).
///
/// Every array is allocated once at its final size; the three column groups (continuous,
/// b, b̃) own disjoint slices of every output and are filled in parallel, the continuous
/// columns per (camera, axis) block and the b columns per (camera, object) pair.
/// The caller guarantees the sizes (checked by the bindings) and p ≥ 1.
pub fn build(input: &MilpInput) -> MilpModel {
    let lay = Layout { dims: input.dims };
    let Dims { m, n, p } = input.dims;
    let terminal = terminal_rows(input);
    // each (camera, axis) block's continuous columns: the layout's entries and the terminal rows'
    let base_block = 2 * n * p + 7 * (p - 1);
    let mut block_sizes = vec![base_block; 2 * m];
    for t in &terminal {
        block_sizes[t.camera * 2 + t.axis] += usize::from(t.cx != 0.0) + usize::from(t.cv != 0.0);
    }
    let terminal_nnz: usize = block_sizes.iter().sum::<usize>() - 2 * m * base_block;
    let (num_col, num_row, nnz) = (
        lay.num_col(),
        lay.num_row() + terminal.len(),
        lay.num_nz() + terminal_nnz,
    );
    let num_cont = lay.num_cont();
    let mnp = m * n * p;

    let mut col_cost = zeroed::<f64>(num_col);
    let mut col_lower = zeroed::<f64>(num_col);
    let mut col_upper = zeroed::<f64>(num_col);
    let mut integrality = zeroed::<i32>(num_col);
    let mut row_lower = zeroed::<f64>(num_row);
    let mut row_upper = zeroed::<f64>(num_row);
    let mut a_start = zeroed::<i32>(num_col + 1);
    let mut a_index = zeroed::<i32>(nnz);
    let mut a_value = zeroed::<f64>(nnz);

    let nnz_cont = 2 * m * base_block + terminal_nnz;
    let nnz_b = 5 * mnp;

    let (idx_cont, rest) = a_index.split_at_mut(nnz_cont);
    let (idx_b, idx_bt) = rest.split_at_mut(nnz_b);
    let (val_cont, rest) = a_value.split_at_mut(nnz_cont);
    let (val_b, val_bt) = rest.split_at_mut(nnz_b);
    let (end_cont, rest) = a_start[1..].split_at_mut(num_cont);
    let (end_b, end_bt) = rest.split_at_mut(mnp);
    let (lo_cont, _) = col_lower.split_at_mut(num_cont);
    let (up_cont, rest) = col_upper.split_at_mut(num_cont);
    let (up_b, up_bt) = rest.split_at_mut(mnp);
    let (_, rest) = integrality.split_at_mut(num_cont);
    let (int_b, int_bt) = rest.split_at_mut(mnp);
    let (_, cost_bt) = col_cost.split_at_mut(num_cont + mnp);
    let layout_rows = lay.num_row();
    for (r, t) in terminal.iter().enumerate() {
        row_lower[layout_rows + r] = f64::NEG_INFINITY;
        row_upper[layout_rows + r] = t.bound;
    }
    let (rlo_fov, rlo_rest) = row_lower.split_at_mut(4 * mnp);
    let (rup_fov, rup_rest) = row_upper.split_at_mut(4 * mnp);
    let (rlo_rest, _) = rlo_rest.split_at_mut(layout_rows - 4 * mnp);
    let (rup_rest, _) = rup_rest.split_at_mut(layout_rows - 4 * mnp);

    let parallel = mnp >= PARALLEL_MIN_WORK;
    let (terminal, block_sizes) = (&terminal, &block_sizes);
    let mut cont = move || {
        continuous_columns(
            &lay,
            input,
            terminal,
            block_sizes,
            idx_cont,
            val_cont,
            end_cont,
            lo_cont,
            up_cont,
            parallel,
        )
    };
    let mut bt = move || {
        bt_columns(
            &lay,
            input,
            nnz_cont + nnz_b,
            idx_bt,
            val_bt,
            end_bt,
            up_bt,
            int_bt,
            cost_bt,
            rlo_rest,
            rup_rest,
        )
    };
    let mut b = move || {
        b_columns(
            &lay, input, nnz_cont, idx_b, val_b, end_b, up_b, int_b, rlo_fov, rup_fov, parallel,
        )
    };
    if parallel {
        rayon::join(|| rayon::join(cont, bt), b);
    } else {
        cont();
        bt();
        b();
    }

    MilpModel {
        num_col,
        num_row,
        col_cost,
        col_lower,
        col_upper,
        integrality,
        row_lower,
        row_upper,
        a_start,
        a_index,
        a_value,
    }
}

#[inline]
fn bound(input: &MilpInput, i: usize, q: usize, axis: usize, hi: usize) -> f64 {
    input.bounds[((i * 3 + q) * 2 + axis) * 2 + hi]
}

#[inline]
fn initial(input: &MilpInput, i: usize, q: usize, axis: usize) -> f64 {
    input.initial[(i * 3 + q) * 2 + axis]
}

/// Bounds of angle column (i, axis, k): the fixed current value at k = 0, the reachable
/// range when the model is tightened.
#[inline]
fn angle_bounds(input: &MilpInput, i: usize, axis: usize, k: usize) -> (f64, f64) {
    if let Some(reach) = input.reach {
        let t = ((i * 2 + axis) * input.dims.p + k) * 2;
        (reach[t], reach[t + 1])
    } else if k == 0 {
        let x0 = initial(input, i, ANGLE, axis);
        (x0, x0)
    } else {
        (
            bound(input, i, ANGLE, axis, 0),
            bound(input, i, ANGLE, axis, 1),
        )
    }
}

/// Writes entries in order into a column group's slices.
struct Writer<'a> {
    idx: &'a mut [i32],
    val: &'a mut [f64],
    pos: usize,
    base: usize,
}

impl Writer<'_> {
    #[inline(always)]
    fn push(&mut self, row: usize, value: f64) {
        self.idx[self.pos] = row as i32;
        self.val[self.pos] = value;
        self.pos += 1;
    }
    /// Global end offset of the column just written.
    #[inline(always)]
    fn end(&self) -> i32 {
        (self.base + self.pos) as i32
    }
}

/// Consecutive sub-slices of the given sizes (a size may be 0).
fn split_blocks<'a, T>(mut s: &'a mut [T], sizes: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(sizes.len());
    for &size in sizes {
        let (head, tail) = s.split_at_mut(size);
        out.push(head);
        s = tail;
    }
    out
}

/// The 6mp camera columns: FOV rows, dynamics rows (1)–(4) and the terminal rows, and their
/// bounds. `block_sizes` holds each (camera, axis) block's non-zeros.
#[allow(clippy::too_many_arguments)]
fn continuous_columns(
    lay: &Layout,
    input: &MilpInput,
    terminal: &[TerminalRow],
    block_sizes: &[usize],
    idx: &mut [i32],
    val: &mut [f64],
    ends: &mut [i32],
    lower: &mut [f64],
    upper: &mut [f64],
    parallel: bool,
) {
    let Dims { n, p, .. } = lay.dims;
    let dt = input.dt;
    let last = p - 1;
    let first_terminal_row = lay.num_row();
    let offsets: Vec<usize> = block_sizes
        .iter()
        .scan(0, |acc, &size| {
            let start = *acc;
            *acc += size;
            Some(start)
        })
        .collect();
    #[allow(clippy::type_complexity)]
    let body = |(block, (((idx, val), ends), (lower, upper))): (
        usize,
        (
            ((&mut [i32], &mut [f64]), &mut [i32]),
            (&mut [f64], &mut [f64]),
        ),
    )| {
        let (i, axis) = (block / 2, block % 2);
        let mut w = Writer {
            idx,
            val,
            pos: 0,
            base: offsets[block],
        };
        // this block's terminal rows, in row order: after every layout row of their columns
        let mine = || {
            terminal
                .iter()
                .enumerate()
                .filter(move |(_, t)| t.camera == i && t.axis == axis)
        };
        for q in 0..3 {
            for k in 0..p {
                let c = q * p + k;
                if q == ANGLE {
                    (lower[c], upper[c]) = angle_bounds(input, i, axis, k);
                } else if k == 0 {
                    lower[c] = initial(input, i, q, axis);
                    upper[c] = lower[c];
                } else {
                    lower[c] = bound(input, i, q, axis, 0);
                    upper[c] = bound(input, i, q, axis, 1);
                }
                match q {
                    ANGLE => {
                        for j in 0..n {
                            w.push(lay.fov_row(i, j, k, axis, 0), -1.0);
                            w.push(lay.fov_row(i, j, k, axis, 1), 1.0);
                        }
                        if k >= 1 {
                            w.push(lay.dyn_row(i, axis, k - 1, 0), 1.0);
                        }
                        if k < last {
                            w.push(lay.dyn_row(i, axis, k, 0), -1.0);
                        }
                        if k == last {
                            for (r, t) in mine().filter(|(_, t)| t.cx != 0.0) {
                                w.push(first_terminal_row + r, t.cx);
                            }
                        }
                    }
                    RATE => {
                        if k >= 1 {
                            w.push(lay.dyn_row(i, axis, k - 1, 1), 1.0);
                        }
                        if k < last {
                            w.push(lay.dyn_row(i, axis, k, 0), -dt);
                            w.push(lay.dyn_row(i, axis, k, 1), -1.0);
                        }
                        if k == last {
                            for (r, t) in mine().filter(|(_, t)| t.cv != 0.0) {
                                w.push(first_terminal_row + r, t.cv);
                            }
                        }
                    }
                    _ => {
                        if k < last {
                            w.push(lay.dyn_row(i, axis, k, 0), -0.5 * dt * dt);
                            w.push(lay.dyn_row(i, axis, k, 1), -dt);
                        }
                    }
                }
                ends[c] = w.end();
            }
        }
        debug_assert_eq!(w.pos, block_sizes[block]);
    };
    let (idx, val) = (
        split_blocks(idx, block_sizes),
        split_blocks(val, block_sizes),
    );
    if parallel {
        idx.into_par_iter()
            .zip(val)
            .zip(ends.par_chunks_mut(3 * p))
            .zip(lower.par_chunks_mut(3 * p).zip(upper.par_chunks_mut(3 * p)))
            .enumerate()
            .for_each(body);
    } else {
        idx.into_iter()
            .zip(val)
            .zip(ends.chunks_mut(3 * p))
            .zip(lower.chunks_mut(3 * p).zip(upper.chunks_mut(3 * p)))
            .enumerate()
            .for_each(body);
    }
}

/// The mnp columns b(i, j, k) and the FOV rows they own (4 per column, contiguous).
#[allow(clippy::too_many_arguments)]
fn b_columns(
    lay: &Layout,
    input: &MilpInput,
    base: usize,
    idx: &mut [i32],
    val: &mut [f64],
    ends: &mut [i32],
    upper: &mut [f64],
    integrality: &mut [i32],
    row_lower: &mut [f64],
    row_upper: &mut [f64],
    parallel: bool,
) {
    let Dims { n, p, .. } = lay.dims;
    #[allow(clippy::type_complexity)]
    let body = |(pair, (((idx, val), (ends, upper)), (integrality, (row_lower, row_upper)))): (
        usize,
        (
            ((&mut [i32], &mut [f64]), (&mut [i32], &mut [f64])),
            (&mut [i32], (&mut [f64], &mut [f64])),
        ),
    )| {
        let (i, j) = (pair / n, pair % n);
        let mut w = Writer {
            idx,
            val,
            pos: 0,
            base: base + pair * 5 * p,
        };
        for k in 0..p {
            let t = pair * p + k;
            integrality[k] = 1;
            let (half, open) = look_half_view(input, i, t);
            let mut reachable = open;
            for axis in 0..2 {
                let o = input.angles[2 * t + axis];
                let (x_lo, x_hi) = angle_bounds(input, i, axis, k);
                // no angle the camera can reach puts the object inside the (shrunk) view
                reachable &= o - x_hi <= half[axis] && x_lo - o <= half[axis];
                let (m_above, m_below) = big_m(o, x_lo, x_hi, half[axis]);
                // side 0:  −x + M'·b ≤ ν/2 + M' − o      side 1:  x + M'·b ≤ ν/2 + M' + o
                let r = 4 * k + 2 * axis;
                w.push(lay.fov_row(i, j, k, axis, 0), m_above);
                w.push(lay.fov_row(i, j, k, axis, 1), m_below);
                row_lower[r] = f64::NEG_INFINITY;
                row_lower[r + 1] = f64::NEG_INFINITY;
                row_upper[r] = half[axis] + m_above - o;
                row_upper[r + 1] = half[axis] + m_below + o;
            }
            // The paper's model (no reach, no look margins) keeps every geometrically viewable b free.
            let free = if input.reach.is_none() && input.look_margin.is_none() {
                true
            } else {
                reachable
            };
            upper[k] = if input.viewable[t] && free { 1.0 } else { 0.0 };
            w.push(lay.couple_row(j, k), -1.0);
            ends[k] = w.end();
        }
    };
    if parallel {
        idx.par_chunks_mut(5 * p)
            .zip(val.par_chunks_mut(5 * p))
            .zip(ends.par_chunks_mut(p).zip(upper.par_chunks_mut(p)))
            .zip(
                integrality.par_chunks_mut(p).zip(
                    row_lower
                        .par_chunks_mut(4 * p)
                        .zip(row_upper.par_chunks_mut(4 * p)),
                ),
            )
            .enumerate()
            .with_min_len(PAIRS_PER_TASK)
            .for_each(body);
    } else {
        idx.chunks_mut(5 * p)
            .zip(val.chunks_mut(5 * p))
            .zip(ends.chunks_mut(p).zip(upper.chunks_mut(p)))
            .zip(
                integrality
                    .chunks_mut(p)
                    .zip(row_lower.chunks_mut(4 * p).zip(row_upper.chunks_mut(4 * p))),
            )
            .enumerate()
            .for_each(body);
    }
}

/// The np columns b̃(j, k) with the objective, and the rows (27), (40) and dynamics' bounds.
#[allow(clippy::too_many_arguments)]
fn bt_columns(
    lay: &Layout,
    input: &MilpInput,
    base: usize,
    idx: &mut [i32],
    val: &mut [f64],
    ends: &mut [i32],
    upper: &mut [f64],
    integrality: &mut [i32],
    cost: &mut [f64],
    row_lower: &mut [f64],
    row_upper: &mut [f64],
) {
    let Dims { m, n, p } = lay.dims;
    let first_row = 4 * m * n * p; // rows before these slices
    let mut w = Writer {
        idx,
        val,
        pos: 0,
        base,
    };
    for j in 0..n {
        for k in 0..p {
            let c = j * p + k;
            integrality[c] = 1;
            upper[c] = 1.0;
            cost[c] = input.weights[c];
            w.push(lay.couple_row(j, k), 1.0);
            w.push(lay.once_row(j), 1.0);
            ends[c] = w.end();
        }
    }
    // (27) b̃ − Σ b ≤ 0 and (40) Σ b̃ ≤ 1; the dynamics rows are equalities = 0.
    for r in 0..n * p + n {
        row_lower[r] = f64::NEG_INFINITY;
    }
    for j in 0..n {
        row_upper[lay.once_row(j) - first_row] = 1.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arrays of a small test instance; [`SmallInput::paper`] borrows them as the paper's
    /// model as written (no reach, no margins, no pair rows).
    struct SmallInput {
        dims: Dims,
        angles: Vec<f64>,
        viewable: Vec<bool>,
        weights: Vec<f64>,
        fov: Vec<f64>,
        bounds: Vec<f64>,
        initial: Vec<f64>,
    }

    impl SmallInput {
        fn new(dims: Dims) -> Self {
            let Dims { m, n, p } = dims;
            let mut bounds = Vec::new();
            for _ in 0..m {
                for s in [5.0, 10.0, 100.0] {
                    for _ in 0..2 {
                        bounds.extend([-s, s]);
                    }
                }
            }
            SmallInput {
                dims,
                angles: (0..m * n * p * 2).map(|t| 0.01 * t as f64 - 0.3).collect(),
                viewable: vec![true; m * n * p],
                weights: (0..n * p).map(|t| 1.0 + t as f64).collect(),
                fov: vec![0.26; m * 2],
                bounds,
                initial: vec![0.0; m * 6],
            }
        }

        fn paper(&self) -> MilpInput<'_> {
            MilpInput {
                dims: self.dims,
                dt: 0.02,
                angles: &self.angles,
                viewable: &self.viewable,
                weights: &self.weights,
                fov: &self.fov,
                margin: 0.0,
                look_margin: None,
                bounds: &self.bounds,
                initial: &self.initial,
                reach: None,
                terminal: &[],
            }
        }
    }

    /// The paper's model as written of [`SmallInput`].
    fn small_paper_model(dims: Dims) -> MilpModel {
        build(&SmallInput::new(dims).paper())
    }

    #[test]
    fn sizes_match_the_paper() {
        let dims = Dims { m: 2, n: 3, p: 5 };
        let model = small_paper_model(dims);
        let (m, n, p) = (2, 3, 5);
        assert_eq!(model.num_col, 6 * m * p + (m + 1) * n * p);
        assert_eq!(model.num_row, 4 * m * n * p + n * p + n + 4 * m * (p - 1));
        assert_eq!(*model.a_start.last().unwrap() as usize, model.a_value.len());
        // every column's rows strictly increase and lie inside the row range
        for c in 0..model.num_col {
            let (s, e) = (model.a_start[c] as usize, model.a_start[c + 1] as usize);
            for t in s..e {
                assert!((model.a_index[t] as usize) < model.num_row);
                if t > s {
                    assert!(model.a_index[t] > model.a_index[t - 1]);
                }
            }
        }
    }

    #[test]
    fn reachable_angles_contain_every_random_feasible_trajectory() {
        let dims = Dims { m: 1, n: 0, p: 30 };
        let bounds = [
            -1.0, 1.0, -15.7, 15.7, -10.0, 10.0, -10.0, 10.0, -100.0, 100.0, -100.0, 100.0,
        ];
        let initial = [0.9, 0.0, 5.0, -2.0, 50.0, 0.0];
        let dt = 0.02;
        let reach = reachable_angles(dims, dt, &bounds, &initial);
        let mut state = 7u64;
        for _ in 0..2000 {
            let (mut x, mut v) = ([initial[0], initial[1]], [initial[2], initial[3]]);
            let mut a = [initial[4], initial[5]];
            for k in 0..30 {
                for axis in 0..2 {
                    let (lo, hi) = (reach[(axis * 30 + k) * 2], reach[(axis * 30 + k) * 2 + 1]);
                    assert!(
                        x[axis] >= lo - 1e-12 && x[axis] <= hi + 1e-12,
                        "k={k} axis={axis}"
                    );
                }
                let mut ok = true;
                for axis in 0..2 {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                    if k > 0 {
                        a[axis] = if u < 0.4 {
                            100.0
                        } else if u < 0.8 {
                            -100.0
                        } else {
                            200.0 * u - 100.0
                        };
                    }
                    // keep the rate and angle bounds by braking when needed (a feasible trajectory)
                    let v_next = (v[axis] + dt * a[axis]).clamp(-10.0, 10.0);
                    a[axis] = (v_next - v[axis]) / dt;
                    let x_next = x[axis] + dt * v[axis] + 0.5 * dt * dt * a[axis];
                    let (xl, xu) = (bounds[axis * 2], bounds[axis * 2 + 1]);
                    ok &= x_next >= xl && x_next <= xu && a[axis].abs() <= 100.0 + 1e-9;
                    x[axis] = x_next;
                    v[axis] = v_next;
                }
                if !ok {
                    break; // that random trajectory left the bounds: not a feasible plan
                }
            }
        }
        // the range grows with k and starts at the current angle
        assert_eq!(reach[0], 0.9);
        assert!(reach[2 * 29 + 1] - reach[2 * 29] > reach[2 * 5 + 1] - reach[2 * 5]);
    }

    #[test]
    fn big_m_keeps_every_reachable_angle_feasible() {
        for &(o, lo, hi, h) in &[
            (0.3, -15.7, 15.7, 0.13),
            (-20.0, -15.7, 15.7, 0.13),
            (1.0, 1.0, 1.0, 0.1),
        ] {
            let (ma, mb) = big_m(o, lo, hi, h);
            for x in [lo, 0.5 * (lo + hi), hi] {
                assert!(o - x <= h + ma + 1e-12);
                assert!(x - o <= h + mb + 1e-12);
            }
        }
    }

    #[test]
    fn hold_plan_satisfies_every_row() {
        // x = current state everywhere, all binaries 0: the free incumbent of docs/method.md §5.
        let dims = Dims { m: 2, n: 2, p: 4 };
        let model = small_paper_model(dims);
        let x = vec![0.0; model.num_col];
        let mut activity = vec![0.0; model.num_row];
        for c in 0..model.num_col {
            for t in model.a_start[c] as usize..model.a_start[c + 1] as usize {
                activity[model.a_index[t] as usize] += model.a_value[t] * x[c];
            }
        }
        for r in 0..model.num_row {
            assert!(
                activity[r] >= model.row_lower[r] - 1e-12
                    && activity[r] <= model.row_upper[r] + 1e-12,
                "row {r}"
            );
        }
    }
}
