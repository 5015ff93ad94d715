//! The MILP of SPEC §5 assembled in one pass, column-wise (HiGHS's CSC layout).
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

use crate::geometry::Dims;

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
    /// (m, 3, 2, 2) bounds: quantity (angle, rate, accel) × axis (φ, θ) × (lower, upper).
    pub bounds: &'a [f64],
    /// (m, 3, 2) current state: quantity × axis.
    pub initial: &'a [f64],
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

/// Assembles the whole MILP (maximisation; `col_cost` holds the weights).
///
/// The caller guarantees the sizes (checked by the bindings) and p ≥ 1.
pub fn build(input: &MilpInput) -> MilpModel {
    let lay = Layout { dims: input.dims };
    let Dims { m, n, p } = input.dims;
    let dt = input.dt;
    let num_col = lay.num_col();
    let num_row = lay.num_row();
    let nnz = lay.num_nz();
    let inf = f64::INFINITY;

    let mut col_cost = vec![0.0; num_col];
    let mut col_lower = vec![0.0; num_col];
    let mut col_upper = vec![0.0; num_col];
    let mut integrality = vec![0i32; num_col];
    let mut row_lower = vec![-inf; num_row];
    let mut row_upper = vec![0.0; num_row];
    let mut a_start = vec![0i32; num_col + 1];
    let mut a_index = vec![0i32; nnz];
    let mut a_value = vec![0.0f64; nnz];

    let bound = |i: usize, q: usize, axis: usize, hi: usize| input.bounds[((i * 3 + q) * 2 + axis) * 2 + hi];
    let init = |i: usize, q: usize, axis: usize| input.initial[(i * 3 + q) * 2 + axis];

    // Column bounds of the continuous part; step 0 is the fixed current state.
    for i in 0..m {
        for axis in 0..2 {
            for q in 0..3 {
                for k in 0..p {
                    let c = lay.cont(i, axis, q, k);
                    if k == 0 {
                        col_lower[c] = init(i, q, axis);
                        col_upper[c] = init(i, q, axis);
                    } else {
                        col_lower[c] = bound(i, q, axis, 0);
                        col_upper[c] = bound(i, q, axis, 1);
                    }
                }
            }
        }
    }

    // One pass over columns in order; `pos` is the next free non-zero slot.
    let mut pos = 0usize;
    let mut col = 0usize;
    let mut push = |row: usize, value: f64, pos: &mut usize| {
        a_index[*pos] = row as i32;
        a_value[*pos] = value;
        *pos += 1;
    };
    let last = p - 1;

    for i in 0..m {
        for axis in 0..2 {
            // angle columns
            for k in 0..p {
                for j in 0..n {
                    push(lay.fov_row(i, j, k, axis, 0), -1.0, &mut pos);
                    push(lay.fov_row(i, j, k, axis, 1), 1.0, &mut pos);
                }
                if k >= 1 {
                    push(lay.dyn_row(i, axis, k - 1, 0), 1.0, &mut pos);
                }
                if k < last {
                    push(lay.dyn_row(i, axis, k, 0), -1.0, &mut pos);
                }
                col += 1;
                a_start[col] = pos as i32;
            }
            // rate columns
            for k in 0..p {
                if k >= 1 {
                    push(lay.dyn_row(i, axis, k - 1, 1), 1.0, &mut pos);
                }
                if k < last {
                    push(lay.dyn_row(i, axis, k, 0), -dt, &mut pos);
                    push(lay.dyn_row(i, axis, k, 1), -1.0, &mut pos);
                }
                col += 1;
                a_start[col] = pos as i32;
            }
            // acceleration columns
            for k in 0..p {
                if k < last {
                    push(lay.dyn_row(i, axis, k, 0), -0.5 * dt * dt, &mut pos);
                    push(lay.dyn_row(i, axis, k, 1), -dt, &mut pos);
                }
                col += 1;
                a_start[col] = pos as i32;
            }
        }
    }

    // b columns and the field-of-view row bounds they own.
    for i in 0..m {
        let half = [0.5 * input.fov[2 * i] - input.margin, 0.5 * input.fov[2 * i + 1] - input.margin];
        for j in 0..n {
            for k in 0..p {
                let t = (i * n + j) * p + k;
                let c = lay.b(i, j, k);
                integrality[c] = 1;
                col_upper[c] = if input.viewable[t] { 1.0 } else { 0.0 };
                for axis in 0..2 {
                    let o = input.angles[2 * t + axis];
                    let xc = lay.cont(i, axis, ANGLE, k);
                    let (m_above, m_below) = big_m(o, col_lower[xc], col_upper[xc], half[axis]);
                    // side 0:  −x + M'·b ≤ ν/2 + M' − o
                    let r0 = lay.fov_row(i, j, k, axis, 0);
                    push(r0, m_above, &mut pos);
                    row_upper[r0] = half[axis] + m_above - o;
                    // side 1:   x + M'·b ≤ ν/2 + M' + o
                    let r1 = lay.fov_row(i, j, k, axis, 1);
                    push(r1, m_below, &mut pos);
                    row_upper[r1] = half[axis] + m_below + o;
                }
                push(lay.couple_row(j, k), -1.0, &mut pos);
                col += 1;
                a_start[col] = pos as i32;
            }
        }
    }

    // b̃ columns: (27) and (40); the objective lives here.
    for j in 0..n {
        row_upper[lay.once_row(j)] = 1.0;
        for k in 0..p {
            let c = lay.bt(j, k);
            integrality[c] = 1;
            col_upper[c] = 1.0;
            col_cost[c] = input.weights[j * p + k];
            push(lay.couple_row(j, k), 1.0, &mut pos);
            push(lay.once_row(j), 1.0, &mut pos);
            col += 1;
            a_start[col] = pos as i32;
        }
    }

    // Dynamics rows are equalities.
    for i in 0..m {
        for axis in 0..2 {
            for k in 0..last {
                for eq in 0..2 {
                    let r = lay.dyn_row(i, axis, k, eq);
                    row_lower[r] = 0.0;
                    row_upper[r] = 0.0;
                }
            }
        }
    }

    debug_assert_eq!(col, num_col);
    debug_assert_eq!(pos, nnz);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn small_input(dims: Dims) -> (Vec<f64>, Vec<bool>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let Dims { m, n, p } = dims;
        let angles: Vec<f64> = (0..m * n * p * 2).map(|t| 0.01 * t as f64 - 0.3).collect();
        let viewable = vec![true; m * n * p];
        let weights: Vec<f64> = (0..n * p).map(|t| 1.0 + t as f64).collect();
        let fov = vec![0.26; m * 2];
        let mut bounds = Vec::new();
        for _ in 0..m {
            for s in [5.0, 10.0, 100.0] {
                for _ in 0..2 {
                    bounds.extend([-s, s]);
                }
            }
        }
        let initial = vec![0.0; m * 6];
        (angles, viewable, weights, fov, bounds, initial)
    }

    #[test]
    fn sizes_match_the_paper() {
        let dims = Dims { m: 2, n: 3, p: 5 };
        let (angles, viewable, weights, fov, bounds, initial) = small_input(dims);
        let model = build(&MilpInput { dims, dt: 0.02, angles: &angles, viewable: &viewable, weights: &weights, fov: &fov, margin: 0.0, bounds: &bounds, initial: &initial });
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
    fn big_m_keeps_every_reachable_angle_feasible() {
        for &(o, lo, hi, h) in &[(0.3, -15.7, 15.7, 0.13), (-20.0, -15.7, 15.7, 0.13), (1.0, 1.0, 1.0, 0.1)] {
            let (ma, mb) = big_m(o, lo, hi, h);
            for x in [lo, 0.5 * (lo + hi), hi] {
                assert!(o - x <= h + ma + 1e-12);
                assert!(x - o <= h + mb + 1e-12);
            }
        }
    }

    #[test]
    fn hold_plan_satisfies_every_row() {
        // x = current state everywhere, all binaries 0: the free incumbent of SPEC §5.
        let dims = Dims { m: 2, n: 2, p: 4 };
        let (angles, viewable, weights, fov, bounds, initial) = small_input(dims);
        let model = build(&MilpInput { dims, dt: 0.02, angles: &angles, viewable: &viewable, weights: &weights, fov: &fov, margin: 0.0, bounds: &bounds, initial: &initial });
        let x = vec![0.0; model.num_col];
        let mut activity = vec![0.0; model.num_row];
        for c in 0..model.num_col {
            for t in model.a_start[c] as usize..model.a_start[c + 1] as usize {
                activity[model.a_index[t] as usize] += model.a_value[t] * x[c];
            }
        }
        for r in 0..model.num_row {
            assert!(activity[r] >= model.row_lower[r] - 1e-12 && activity[r] <= model.row_upper[r] + 1e-12, "row {r}");
        }
    }
}
