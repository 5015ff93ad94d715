//! Object positions in each camera's local angles (docs/method.md §3, paper eqs. (31)–(35)) and the
//! azimuth unwrapping of docs/method.md §3. Pure kernels over flat, C-ordered slices.

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::fastmath;

pub const TWO_PI: f64 = 2.0 * PI;

/// Problem sizes: m cameras, n objects, p planning steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dims {
    pub m: usize,
    pub n: usize,
    pub p: usize,
}

/// Raw local angles of one camera–object–step triple.
///
/// Returns `(o_phi, o_theta, viewable)`. `asin(δ_y / l)` is computed as
/// `atan2(δ_y, √(δ_x² + δ_z²))` and `atan2(Δ_z, Δ_x)` as `atan2(δ_z, δ_x)`: the same angles
/// without the divisions by l, and both through the fast full-precision [`fastmath::atan2`].
/// An object exactly at the camera (l = 0) has no direction: its angles are those of the zero
/// vector (0 minus the mount) and `viewable` is false, so no NaN ever reaches the model.
#[inline(always)]
pub fn local_angle(delta: [f64; 3], mount_phi: f64, mount_theta: f64) -> (f64, f64, bool) {
    let h2 = delta[0] * delta[0] + delta[2] * delta[2];
    if h2 + delta[1] * delta[1] > 0.0 {
        let o_phi = fastmath::atan2(delta[1], h2.sqrt()) - mount_phi;
        let o_theta = fastmath::atan2(delta[2], delta[0]) - mount_theta;
        (o_phi, o_theta, true)
    } else {
        (-mount_phi, -mount_theta, false)
    }
}

/// Minimum number of camera–object pairs per parallel task: below it, splitting costs more
/// than it saves.
const PAIRS_PER_TASK: usize = 64;

/// Work (camera–object–step triples) below which kernels stay on the calling thread: waking
/// the thread pool costs tens of microseconds, far more on a loaded machine.
pub const PARALLEL_MIN_WORK: usize = 1 << 15;

/// Batched local angles over m × n × p, parallel over (camera, object) series.
///
/// * `cameras`: (m, p, 3) camera positions per step.
/// * `mount`: (m, 2) mount orientation (c_phi, c_theta).
/// * `objects`: (n, p, 3) object positions per step.
/// * `theta0`: `Some((m,))` current azimuth offsets to unwrap the azimuth against in the same
///   pass ([`unwrap_series`]), `None` for the raw angles of eqs. (31)–(35).
/// * `out`: (m, n, p, 2) angles (o_phi, o_theta).
/// * `viewable`: (m, n, p), false where the object sits exactly at the camera.
pub fn local_angles(
    dims: Dims,
    cameras: &[f64],
    mount: &[f64],
    objects: &[f64],
    theta0: Option<&[f64]>,
    out: &mut [f64],
    viewable: &mut [bool],
) {
    let Dims { m, n, p } = dims;
    debug_assert_eq!(cameras.len(), m * p * 3);
    debug_assert_eq!(mount.len(), m * 2);
    debug_assert_eq!(objects.len(), n * p * 3);
    debug_assert_eq!(out.len(), m * n * p * 2);
    debug_assert_eq!(viewable.len(), m * n * p);
    if p == 0 || m * n == 0 {
        return;
    }
    let body = |(pair, (series, ok)): (usize, (&mut [f64], &mut [bool]))| {
        let (i, j) = (pair / n, pair % n);
        let (c_phi, c_theta) = (mount[2 * i], mount[2 * i + 1]);
        let cam = &cameras[i * p * 3..(i + 1) * p * 3];
        let obj = &objects[j * p * 3..(j + 1) * p * 3];
        for k in 0..p {
            let delta = [
                obj[3 * k] - cam[3 * k],
                obj[3 * k + 1] - cam[3 * k + 1],
                obj[3 * k + 2] - cam[3 * k + 2],
            ];
            let (a_phi, a_theta, v) = local_angle(delta, c_phi, c_theta);
            series[2 * k] = a_phi;
            series[2 * k + 1] = a_theta;
            ok[k] = v;
        }
        if let Some(t0) = theta0 {
            unwrap_series(series, t0[i]);
        }
    };
    if m * n * p < PARALLEL_MIN_WORK {
        out.chunks_mut(2 * p)
            .zip(viewable.chunks_mut(p))
            .enumerate()
            .for_each(body);
    } else {
        out.par_chunks_mut(2 * p)
            .zip(viewable.par_chunks_mut(p))
            .enumerate()
            .with_min_len(PAIRS_PER_TASK)
            .for_each(body);
    }
}

/// Unwraps the azimuth of every (camera, object) series in place (docs/method.md §3, **decision**).
///
/// Along k, every jump larger than π is undone by a whole turn; then the whole series is
/// shifted by the number of turns that brings its first value nearest the camera's current
/// azimuth offset `theta0[i]`. Turns are counted as integers and applied as
/// `theta + 2π·turns`, so the result does not depend on summation order (the NumPy twin
/// computes exactly the same floats).
///
/// * `angles`: (m, n, p, 2), the azimuth is component 1.
/// * `theta0`: (m,) current azimuth offsets θ⁽ⁱ⁾[1].
pub fn unwrap_azimuth(dims: Dims, angles: &mut [f64], theta0: &[f64]) {
    let Dims { m, n, p } = dims;
    debug_assert_eq!(angles.len(), m * n * p * 2);
    debug_assert_eq!(theta0.len(), m);
    if p == 0 || m * n == 0 {
        return;
    }
    let body = |(pair, series): (usize, &mut [f64])| unwrap_series(series, theta0[pair / n]);
    if m * n * p < PARALLEL_MIN_WORK {
        angles.chunks_mut(2 * p).enumerate().for_each(body);
    } else {
        angles
            .par_chunks_mut(2 * p)
            .enumerate()
            .with_min_len(PAIRS_PER_TASK)
            .for_each(body);
    }
}

/// Unwraps one interleaved (phi, theta) series of p steps; see [`unwrap_azimuth`].
#[inline]
pub fn unwrap_series(series: &mut [f64], theta0: f64) {
    let p = series.len() / 2;
    if p == 0 {
        return;
    }
    let first = series[1];
    let shift = ((theta0 - first) / TWO_PI + 0.5).floor();
    let mut turns = shift;
    let mut prev = first;
    series[1] = first + TWO_PI * turns;
    for k in 1..p {
        let raw = series[2 * k + 1];
        turns -= ((raw - prev) / TWO_PI + 0.5).floor();
        prev = raw;
        series[2 * k + 1] = raw + TWO_PI * turns;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_down_camera_sees_object_below_at_zero_tilt() {
        let (phi, _theta, ok) = local_angle([0.0, -100.0, 0.0], -PI / 2.0, 0.0);
        assert!(ok);
        assert!(phi.abs() < 1e-15);
    }

    #[test]
    fn object_at_camera_is_finite_and_not_viewable() {
        let (phi, theta, ok) = local_angle([0.0, 0.0, 0.0], -PI / 2.0, 0.3);
        assert!(!ok);
        assert!(phi.is_finite() && theta.is_finite());
    }

    #[test]
    fn azimuth_follows_atan2_of_z_over_x() {
        let (phi, theta, _) = local_angle([1.0, 0.0, 1.0], 0.0, 0.0);
        assert!((theta - PI / 4.0).abs() < 1e-15);
        assert!(phi.abs() < 1e-15);
    }

    #[test]
    fn unwrap_removes_jumps_and_shifts_to_current_azimuth() {
        // An object circling the camera: raw azimuth wraps from +π to −π.
        let p = 40;
        let mut s = vec![0.0; 2 * p];
        for k in 0..p {
            let a = 3.0 + 0.1 * k as f64; // continuous, passes π
            s[2 * k + 1] = (a.sin()).atan2(a.cos());
        }
        unwrap_series(&mut s, 4.0 * PI);
        for k in 0..p {
            let want = 3.0 + 0.1 * k as f64 + 4.0 * PI;
            assert!(
                (s[2 * k + 1] - want).abs() < 1e-12,
                "k={k}: {} vs {want}",
                s[2 * k + 1]
            );
        }
    }

    proptest::proptest! {
        #![proptest_config(crate::fuzz::suite_config())]

        #[test]
        fn unwrapped_steps_never_jump_more_than_pi(raw in proptest::collection::vec(-PI..PI, 2..50), t0 in -20.0f64..20.0) {
            let mut s: Vec<f64> = raw.iter().flat_map(|&t| [0.0, t]).collect();
            unwrap_series(&mut s, t0);
            for k in 1..raw.len() {
                proptest::prop_assert!((s[2 * k + 1] - s[2 * k - 1]).abs() <= PI + 1e-9);
                // same direction modulo whole turns
                let turns = (s[2 * k + 1] - raw[k]) / TWO_PI;
                proptest::prop_assert!((turns - turns.round()).abs() < 1e-9);
            }
            proptest::prop_assert!((s[1] - t0).abs() <= PI + 1e-9);
        }
    }
}
