//! A bank of constant-acceleration Kalman filters (docs/method.md §6, paper eqs. (42)–(48)).
//!
//! State order s = (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈); positions are components 0, 3, 6.
//! The arithmetic follows filterpy's `KalmanFilter` (predict `P = F P Fᵀ + Q`, update with
//! `S⁻¹` and the Joseph form) so the bank can be checked against it step by step.

use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

pub type Mat9 = SMatrix<f64, 9, 9>;
pub type Vec9 = SVector<f64, 9>;
pub type Mat3 = SMatrix<f64, 3, 3>;
pub type Mat93 = SMatrix<f64, 9, 3>;

pub const POSITION: [usize; 3] = [0, 3, 6];

/// Transition K = blockdiag(F₁, F₁, F₁), F₁ = [[1, Δt, Δt²/2], [0, 1, Δt], [0, 0, 1]].
pub fn transition(dt: f64) -> Mat9 {
    let mut f = Mat9::zeros();
    for a in 0..3 {
        let o = 3 * a;
        f[(o, o)] = 1.0;
        f[(o, o + 1)] = dt;
        f[(o, o + 2)] = 0.5 * dt * dt;
        f[(o + 1, o + 1)] = 1.0;
        f[(o + 1, o + 2)] = dt;
        f[(o + 2, o + 2)] = 1.0;
    }
    f
}

/// Process noise Q = σ² Σᵢ Kᵢ Kᵢᵀ with Kᵢ = (Δt²/2, Δt, 1) on axis i (eqs. (45)–(47)).
pub fn process_noise(dt: f64, accel_noise_var: f64) -> Mat9 {
    let g = [0.5 * dt * dt, dt, 1.0];
    let mut q = Mat9::zeros();
    for a in 0..3 {
        for r in 0..3 {
            for c in 0..3 {
                q[(3 * a + r, 3 * a + c)] = accel_noise_var * g[r] * g[c];
            }
        }
    }
    q
}

#[inline]
fn load_mean(means: &[f64], j: usize) -> Vec9 {
    Vec9::from_column_slice(&means[9 * j..9 * j + 9])
}

/// Loads a row-major 9×9 block (NumPy's C order) into a column-major nalgebra matrix.
#[inline]
fn load_cov(covs: &[f64], j: usize) -> Mat9 {
    Mat9::from_row_slice(&covs[81 * j..81 * j + 81])
}

#[inline]
fn store_cov(covs: &mut [f64], j: usize, p: &Mat9) {
    let dst = &mut covs[81 * j..81 * j + 81];
    for r in 0..9 {
        for c in 0..9 {
            dst[9 * r + c] = p[(r, c)];
        }
    }
}

/// Largest eigenvalue of a symmetric 3×3 matrix.
///
/// Closed form (the trigonometric solution of the characteristic cubic, ~20 flops and one
/// acos/cos) where it is accurate; where the two largest eigenvalues nearly coincide the cubic
/// is ill-conditioned, and an iterative symmetric eigensolver takes over.
#[inline]
pub fn lambda_max3(a: &Mat3) -> f64 {
    let off = a[(0, 1)] * a[(0, 1)] + a[(0, 2)] * a[(0, 2)] + a[(1, 2)] * a[(1, 2)];
    let (d0, d1, d2) = (a[(0, 0)], a[(1, 1)], a[(2, 2)]);
    if off == 0.0 {
        return d0.max(d1).max(d2);
    }
    let q = (d0 + d1 + d2) / 3.0;
    let (e0, e1, e2) = (d0 - q, d1 - q, d2 - q);
    let p = ((e0 * e0 + e1 * e1 + e2 * e2 + 2.0 * off) / 6.0).sqrt();
    // det(B) / 2 with B = (A − qI) / p
    let det = e0 * (e1 * e2 - a[(1, 2)] * a[(1, 2)])
        - a[(0, 1)] * (a[(0, 1)] * e2 - a[(1, 2)] * a[(0, 2)])
        + a[(0, 2)] * (a[(0, 1)] * a[(1, 2)] - e1 * a[(0, 2)]);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    // Near r = −1 (two largest eigenvalues equal) d cos(acos(r)/3)/dr blows up like
    // 1/√(1 + r); beyond 1e-3 the rounding of det(B) costs at most ~1e-14 relative.
    if r < -1.0 + 1e-3 {
        return a.symmetric_eigenvalues().max();
    }
    q + 2.0 * p * (r.acos() / 3.0).cos()
}

/// Minimum filters per parallel task.
const FILTERS_PER_TASK: usize = 16;

/// Filters below which the bank stays on the calling thread (see `PARALLEL_MIN_WORK`).
const PARALLEL_MIN_FILTERS: usize = 200;

/// Per-axis process noise block σ² g gᵀ, g = (Δt²/2, Δt, 1).
fn axis_noise(q: &Mat9) -> [[f64; 3]; 3] {
    let mut b = [[0.0; 3]; 3];
    for (r, row) in b.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = q[(r, c)];
        }
    }
    b
}

/// x ← F x for one state, F = blockdiag(F₁, F₁, F₁) applied axis by axis.
#[inline(always)]
fn propagate_mean(x: &mut [f64], dt: f64) {
    let h = 0.5 * dt * dt;
    for a in 0..3 {
        let o = 3 * a;
        x[o] += dt * x[o + 1] + h * x[o + 2];
        x[o + 1] += dt * x[o + 2];
    }
}

/// P ← F P Fᵀ + Q for one row-major 9×9 covariance, block by block: each 3×3 block becomes
/// F₁ X F₁ᵀ (F₁ upper triangular), Q is added on the diagonal blocks. ~10× fewer flops than
/// the dense product.
#[inline(always)]
fn propagate_cov(p: &mut [f64], dt: f64, qa: &[[f64; 3]; 3]) {
    let h = 0.5 * dt * dt;
    for a in 0..3 {
        for b in 0..3 {
            let at = |r: usize, c: usize| 9 * (3 * a + r) + 3 * b + c;
            let mut t = [[0.0; 3]; 3];
            for c in 0..3 {
                let (x0, x1, x2) = (p[at(0, c)], p[at(1, c)], p[at(2, c)]);
                t[0][c] = x0 + dt * x1 + h * x2;
                t[1][c] = x1 + dt * x2;
                t[2][c] = x2;
            }
            for (r, tr) in t.iter().enumerate() {
                let y0 = tr[0] + dt * tr[1] + h * tr[2];
                let y1 = tr[1] + dt * tr[2];
                let y2 = tr[2];
                let diag = if a == b { qa[r] } else { [0.0; 3] };
                p[at(r, 0)] = y0 + diag[0];
                p[at(r, 1)] = y1 + diag[1];
                p[at(r, 2)] = y2 + diag[2];
            }
        }
    }
}

/// One prediction step for every filter, in place. `means` (n, 9), `covs` (n, 9, 9).
/// `f` must be [`transition`]`(dt)` and `q` [`process_noise`]`(dt, σ²)`: the block structure
/// of both is used.
pub fn predict(means: &mut [f64], covs: &mut [f64], dt: f64, q: &Mat9) {
    let qa = axis_noise(q);
    let body = |(x, p): (&mut [f64], &mut [f64])| {
        propagate_mean(x, dt);
        propagate_cov(p, dt, &qa);
    };
    if means.len() / 9 < PARALLEL_MIN_FILTERS {
        means.chunks_mut(9).zip(covs.chunks_mut(81)).for_each(body);
    } else {
        means
            .par_chunks_mut(9)
            .zip(covs.par_chunks_mut(81))
            .with_min_len(FILTERS_PER_TASK)
            .for_each(body);
    }
}

/// Position measurement update of the filters with `mask[j]`, in place; `z` (n, 3).
/// Returns false (and leaves that filter unchanged) where the innovation covariance is
/// singular, which a positive measurement variance rules out.
pub fn update(
    means: &mut [f64],
    covs: &mut [f64],
    mask: &[bool],
    z: &[f64],
    meas_var: f64,
) -> bool {
    let n = means.len() / 9;
    let mut all_ok = true;
    for j in 0..n {
        if !mask[j] {
            continue;
        }
        let x = load_mean(means, j);
        let p = load_cov(covs, j);
        // H picks positions: P Hᵀ is the three position columns of P.
        let pht = Mat93::from_fn(|r, c| p[(r, POSITION[c])]);
        let s = Mat3::from_fn(|r, c| pht[(POSITION[r], c)] + if r == c { meas_var } else { 0.0 });
        let Some(si) = s.try_inverse() else {
            all_ok = false;
            continue;
        };
        let k = pht * si;
        let y = nalgebra::Vector3::new(z[3 * j] - x[0], z[3 * j + 1] - x[3], z[3 * j + 2] - x[6]);
        let x_new = x + k * y;
        // Joseph form, as filterpy: (I − KH) P (I − KH)ᵀ + K R Kᵀ.
        let mut i_kh = Mat9::identity();
        for r in 0..9 {
            for c in 0..3 {
                i_kh[(r, POSITION[c])] -= k[(r, c)];
            }
        }
        let p_new = i_kh * p * i_kh.transpose() + (k * k.transpose()) * meas_var;
        means[9 * j..9 * j + 9].copy_from_slice(x_new.as_slice());
        store_cov(covs, j, &p_new);
    }
    all_ok
}

/// Forecast of every filter over `steps` steps without changing the bank.
///
/// Step 0 is the current estimate; step k applies k predictions. Outputs:
/// `pos` (n, steps, 3), `pos_cov` (n, steps, 3, 3), `lam` (n, steps) = λ_max(pos_cov).
#[allow(clippy::too_many_arguments)]
pub fn forecast(
    means: &[f64],
    covs: &[f64],
    dt: f64,
    q: &Mat9,
    steps: usize,
    pos: &mut [f64],
    pos_cov: &mut [f64],
    lam: &mut [f64],
) {
    if steps == 0 {
        return;
    }
    let qa = axis_noise(q);
    #[allow(clippy::type_complexity)]
    let body = |(j, ((pos, pos_cov), lam)): (usize, ((&mut [f64], &mut [f64]), &mut [f64]))| {
        let mut x = [0.0; 9];
        x.copy_from_slice(&means[9 * j..9 * j + 9]);
        let mut p = [0.0; 81];
        p.copy_from_slice(&covs[81 * j..81 * j + 81]);
        for k in 0..steps {
            if k > 0 {
                propagate_mean(&mut x, dt);
                propagate_cov(&mut p, dt, &qa);
            }
            let block = Mat3::from_fn(|r, c| p[9 * POSITION[r] + POSITION[c]]);
            for a in 0..3 {
                pos[3 * k + a] = x[POSITION[a]];
                for c in 0..3 {
                    pos_cov[9 * k + 3 * a + c] = block[(a, c)];
                }
            }
            lam[k] = lambda_max3(&block);
        }
    };
    if (means.len() / 9) * steps < PARALLEL_MIN_FILTERS * 30 {
        pos.chunks_mut(3 * steps)
            .zip(pos_cov.chunks_mut(9 * steps))
            .zip(lam.chunks_mut(steps))
            .enumerate()
            .for_each(body);
    } else {
        pos.par_chunks_mut(3 * steps)
            .zip(pos_cov.par_chunks_mut(9 * steps))
            .zip(lam.par_chunks_mut(steps))
            .enumerate()
            .with_min_len(FILTERS_PER_TASK)
            .for_each(body);
    }
}

/// λ_max of a batch of symmetric 3×3 matrices, `mats` (N, 3, 3) row-major.
pub fn lambda_max_batch(mats: &[f64], out: &mut [f64]) {
    let body = |(t, o): (usize, &mut f64)| {
        *o = lambda_max3(&Mat3::from_row_slice(&mats[9 * t..9 * t + 9]))
    };
    if out.len() < PARALLEL_MIN_FILTERS * 30 {
        out.iter_mut().enumerate().for_each(body);
    } else {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(body);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forecast_step_zero_is_the_current_estimate() {
        let means: Vec<f64> = (0..9).map(|v| v as f64).collect();
        let covs: Vec<f64> = Mat9::identity().as_slice().to_vec();
        let q = process_noise(0.02, 0.1);
        let (mut pos, mut pc, mut lam) = (vec![0.0; 6], vec![0.0; 18], vec![0.0; 2]);
        forecast(&means, &covs, 0.02, &q, 2, &mut pos, &mut pc, &mut lam);
        assert_eq!(&pos[..3], &[0.0, 3.0, 6.0]);
        assert!((lam[0] - 1.0).abs() < 1e-14);
        assert!(lam[1] > 1.0);
        // x advances by Δt·ẋ + Δt²/2·ẍ
        assert!((pos[3] - (0.0 + 0.02 * 1.0 + 0.0002 * 2.0)).abs() < 1e-14);
    }

    #[test]
    fn update_shrinks_position_variance_only_for_masked_filters() {
        let means = vec![0.0; 18];
        let mut covs = Vec::new();
        covs.extend_from_slice(Mat9::identity().as_slice());
        covs.extend_from_slice(Mat9::identity().as_slice());
        let (mut m2, mut c2) = (means.clone(), covs.clone());
        assert!(update(
            &mut m2,
            &mut c2,
            &[true, false],
            &[1.0, 2.0, 3.0, 0.0, 0.0, 0.0],
            1e-3
        ));
        assert!(c2[0] < 1e-2);
        assert_eq!(&c2[81..], &covs[81..]);
        assert!((m2[0] - 1.0 / 1.001).abs() < 1e-12);
        assert_eq!(&m2[9..], &means[9..]);
    }

    #[test]
    fn structured_predict_equals_dense_f_p_ft_plus_q() {
        let dt = 0.05;
        let (f, q) = (transition(dt), process_noise(dt, 0.3));
        let a = Mat9::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 - 5.0);
        let p0 = a * a.transpose();
        let x0 = Vec9::from_fn(|r, _| r as f64 * 0.7 - 2.0);
        let mut means = x0.as_slice().to_vec();
        let mut covs: Vec<f64> = (0..81).map(|t| p0[(t / 9, t % 9)]).collect();
        predict(&mut means, &mut covs, dt, &q);
        let want_p = f * p0 * f.transpose() + q;
        let want_x = f * x0;
        for t in 0..81 {
            assert!((covs[t] - want_p[(t / 9, t % 9)]).abs() < 1e-12 * want_p.amax());
        }
        for r in 0..9 {
            assert!((means[r] - want_x[r]).abs() < 1e-13);
        }
    }

    #[test]
    fn lambda_max_closed_form_matches_the_iterative_solver() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..5000 {
            let b = Mat3::from_fn(|_, _| next());
            let mut a = b * b.transpose();
            if case % 3 == 0 {
                // nearly repeated largest eigenvalue: the ill-conditioned case of the cubic
                let v = nalgebra::Vector3::new(next(), next(), next()).normalize();
                a = Mat3::identity() * 2.0 - v * v.transpose() * (1e-9 * next().abs());
            }
            let want = a.symmetric_eigenvalues().max();
            let got = lambda_max3(&a);
            assert!(
                (got - want).abs() <= 1e-13 * want.abs().max(1e-300),
                "case {case}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn lambda_max_of_diagonal() {
        let mut out = [0.0];
        lambda_max_batch(&[1.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 2.0], &mut out);
        assert!((out[0] - 5.0).abs() < 1e-14);
    }
}
