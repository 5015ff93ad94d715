//! A bank of constant-acceleration Kalman filters (SPEC §6, paper eqs. (42)–(48)).
//!
//! State order s = (x, ẋ, ẍ, y, ẏ, ÿ, z, ż, z̈); positions are components 0, 3, 6.
//! The arithmetic follows filterpy's `KalmanFilter` (predict `P = F P Fᵀ + Q`, update with
//! `S⁻¹` and the Joseph form) so the bank can be checked against it step by step.

use nalgebra::{SMatrix, SVector};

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

#[inline]
fn position_block(p: &Mat9) -> Mat3 {
    Mat3::from_fn(|r, c| p[(POSITION[r], POSITION[c])])
}

/// Largest eigenvalue of a symmetric 3×3 matrix.
#[inline]
pub fn lambda_max3(a: &Mat3) -> f64 {
    a.symmetric_eigenvalues().max()
}

/// One prediction step for every filter, in place. `means` (n, 9), `covs` (n, 9, 9).
pub fn predict(means: &mut [f64], covs: &mut [f64], f: &Mat9, q: &Mat9) {
    let n = means.len() / 9;
    let ft = f.transpose();
    for j in 0..n {
        let x = f * load_mean(means, j);
        means[9 * j..9 * j + 9].copy_from_slice(x.as_slice());
        let p = f * load_cov(covs, j) * ft + q;
        store_cov(covs, j, &p);
    }
}

/// Position measurement update of the filters with `mask[j]`, in place; `z` (n, 3).
/// Returns false (and leaves that filter unchanged) where the innovation covariance is
/// singular, which a positive measurement variance rules out.
pub fn update(means: &mut [f64], covs: &mut [f64], mask: &[bool], z: &[f64], meas_var: f64) -> bool {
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
pub fn forecast(
    means: &[f64],
    covs: &[f64],
    f: &Mat9,
    q: &Mat9,
    steps: usize,
    pos: &mut [f64],
    pos_cov: &mut [f64],
    lam: &mut [f64],
) {
    let n = means.len() / 9;
    let ft = f.transpose();
    for j in 0..n {
        let mut x = load_mean(means, j);
        let mut p = load_cov(covs, j);
        for k in 0..steps {
            if k > 0 {
                x = f * x;
                p = f * p * ft + q;
            }
            let t = j * steps + k;
            for a in 0..3 {
                pos[3 * t + a] = x[POSITION[a]];
            }
            let b = position_block(&p);
            for r in 0..3 {
                for c in 0..3 {
                    pos_cov[9 * t + 3 * r + c] = b[(r, c)];
                }
            }
            lam[t] = lambda_max3(&b);
        }
    }
}

/// λ_max of a batch of symmetric 3×3 matrices, `mats` (N, 3, 3) row-major.
pub fn lambda_max_batch(mats: &[f64], out: &mut [f64]) {
    for (t, o) in out.iter_mut().enumerate() {
        let a = Mat3::from_row_slice(&mats[9 * t..9 * t + 9]);
        *o = lambda_max3(&a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forecast_step_zero_is_the_current_estimate() {
        let means: Vec<f64> = (0..9).map(|v| v as f64).collect();
        let covs: Vec<f64> = Mat9::identity().as_slice().to_vec();
        let (f, q) = (transition(0.02), process_noise(0.02, 0.1));
        let (mut pos, mut pc, mut lam) = (vec![0.0; 6], vec![0.0; 18], vec![0.0; 2]);
        forecast(&means, &covs, &f, &q, 2, &mut pos, &mut pc, &mut lam);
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
        assert!(update(&mut m2, &mut c2, &[true, false], &[1.0, 2.0, 3.0, 0.0, 0.0, 0.0], 1e-3));
        assert!(c2[0] < 1e-2);
        assert_eq!(&c2[81..], &covs[81..]);
        assert!((m2[0] - 1.0 / 1.001).abs() < 1e-12);
        assert_eq!(&m2[9..], &means[9..]);
    }

    #[test]
    fn lambda_max_of_diagonal() {
        let mut out = [0.0];
        lambda_max_batch(&[1.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 2.0], &mut out);
        assert!((out[0] - 5.0).abs() < 1e-14);
    }
}
