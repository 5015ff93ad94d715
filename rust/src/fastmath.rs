//! A double-precision `atan2` that is several times faster than libm's and as accurate for
//! this use (a few ulp): Cephes' `atan` (range reduction to |x| ≤ tan(π/8) plus a 4/5
//! rational approximation, peak relative error ~2e-16) with the quadrant logic of `atan2`.
//! The local-angle kernel is bound by these calls (two per camera–object–step).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

const T3P8: f64 = 2.414_213_562_373_095; // tan(3π/8)
const MOREBITS: f64 = 6.123_233_995_736_766e-17; // π/2 − fl(π/2)

const P: [f64; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
const Q: [f64; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// atan(x) for x ≥ 0.
#[inline(always)]
fn atan_nonneg(x: f64) -> f64 {
    let (base, t, extra) = if x > T3P8 {
        (FRAC_PI_2, -1.0 / x, MOREBITS)
    } else if x <= 0.66 {
        (0.0, x, 0.0)
    } else {
        (FRAC_PI_4, (x - 1.0) / (x + 1.0), 0.5 * MOREBITS)
    };
    let z = t * t;
    let num = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let den = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    base + (t * (z * num / den) + t + extra)
}

/// atan2(y, x) for finite arguments, same branch cuts and signed zeros as libm's.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    if x == 0.0 || y == 0.0 {
        return y.atan2(x); // axes and signed zeros: rare, leave them to libm
    }
    let a = atan_nonneg((y / x).abs());
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            // xorshift: cheap deterministic samples over many magnitudes and all quadrants
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = (state >> 11) as f64 / (1u64 << 53) as f64;
            let scale = 10f64.powf(12.0 * u - 6.0);
            let (y, x) = ((v - 0.5) * scale, (u - 0.5) * 3.0);
            let want = y.atan2(x);
            let got = atan2(y, x);
            worst = worst.max((got - want).abs() / want.abs().max(f64::MIN_POSITIVE));
        }
        assert!(worst < 2e-15, "worst relative error {worst:e}");
    }

    #[test]
    fn axes_and_signed_zeros() {
        for &(y, x) in &[
            (0.0, 1.0),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 0.0),
        ] {
            assert_eq!(
                atan2(y, x).to_bits(),
                f64::atan2(y, x).to_bits(),
                "atan2({y}, {x})"
            );
        }
        assert!((atan2(1.0, -1.0) - 0.75 * PI).abs() < 1e-15);
        assert!((atan2(-1.0, -1.0) + 0.75 * PI).abs() < 1e-15);
    }
}
