//! A fast greedy plan, the MILP's starting incumbent (anytime planning).
//!
//! Camera by camera, the greedy repeatedly picks the look (object j, step k) that pays most per
//! step waited among those the camera can still reach — counting also the objects the camera
//! passes over on its way there, so sweeps through several objects win — and steers there. Reachability is exact
//! for the double integrator: from the current step, the fastest trajectories toward either side
//! (`extreme`) bound every reachable angle, and any angle between them at step K is reached by the
//! convex combination of their accelerations — the dynamics are linear, the limits convex. So
//! every segment is kinematically valid by construction (the caller checks the whole plan anyway).

use crate::geometry::Dims;
use crate::milp::{ACCEL, ANGLE, RATE};

/// Looks per pick (the best by their own weight per step waited) whose segments are scored with
/// the objects they pass over as well.
pub const PASSING_CANDIDATES: usize = 8;

/// What every look-planning kernel (the greedy, the look search of `reach.rs`) plans from;
/// flat C-ordered slices.
#[derive(Clone, Copy)]
pub struct LookInputs<'a> {
    pub dims: Dims,
    pub dt: f64,
    /// (m, n, p, 2) local angles (azimuth unwrapped), as the model uses them.
    pub angles: &'a [f64],
    /// (m, n, p) whether a look is allowed at all (the model's b upper bounds).
    pub allowed: &'a [bool],
    /// (m, n, p, 2) half widths of the view each look must keep the object within.
    pub half: &'a [f64],
    /// (n, p) weights.
    pub weights: &'a [f64],
    /// (m, 3, 2, 2) bounds and (m, 3, 2) current state, as for the MILP.
    pub bounds: &'a [f64],
    pub initial: &'a [f64],
}

impl LookInputs<'_> {
    /// Camera i's (lower, upper) limits on `axis`, indexed by [`ANGLE`], [`RATE`], [`ACCEL`].
    pub fn limits(&self, i: usize, axis: usize) -> [[f64; 2]; 3] {
        let b = |q: usize, side: usize| self.bounds[((i * 3 + q) * 2 + axis) * 2 + side];
        [ANGLE, RATE, ACCEL].map(|q| [b(q, 0), b(q, 1)])
    }

    /// Camera i's current angle, rate and acceleration on `axis` (same indices).
    pub fn current(&self, i: usize, axis: usize) -> [f64; 3] {
        [ANGLE, RATE, ACCEL].map(|q| self.initial[(i * 3 + q) * 2 + axis])
    }
}

/// Inputs of [`greedy_plan`]: the looks (`g.angles`, ... through `Deref`) and the pass's settings.
pub struct GreedyInput<'a> {
    pub looks: LookInputs<'a>,
    /// A look's score is its weight / (1 + wait_penalty · steps waited) (deterministic pass).
    pub wait_penalty: f64,
    /// Plan the cameras last to first instead of first to last (deterministic pass).
    pub reverse: bool,
}

impl<'a> std::ops::Deref for GreedyInput<'a> {
    type Target = LookInputs<'a>;
    fn deref(&self) -> &LookInputs<'a> {
        &self.looks
    }
}

/// Accelerations of the fastest trajectory toward `dir` (±1) from (x, v) at step `k0`, whose
/// acceleration at `k0` is `a_fixed` if given; fills `acc[k0..p]` and the angles `x_out[k0..p]`.
/// Returns false if it leaves the angle bounds (then it is no trajectory, and the caller skips).
#[allow(clippy::too_many_arguments)]
fn extreme(
    dir: f64,
    x: f64,
    v: f64,
    a_fixed: Option<f64>,
    k0: usize,
    p: usize,
    dt: f64,
    lim: [[f64; 2]; 3],
    acc: &mut [f64],
    x_out: &mut [f64],
) -> bool {
    let (x_lo, x_hi) = (lim[ANGLE][0], lim[ANGLE][1]);
    let (v_lo, v_hi) = (lim[RATE][0], lim[RATE][1]);
    let (a_lo, a_hi) = (lim[ACCEL][0], lim[ACCEL][1]);
    let (mut x, mut v) = (x, v);
    let mut ok = true;
    x_out[k0] = x;
    for k in k0..p {
        let a = match (k == k0, a_fixed) {
            (true, Some(a)) => a,
            _ => {
                // in the frame where `dir` points up: full acceleration, unless the camera could
                // then no longer stop before the angle bound ahead (so a camera near its cable
                // limit still has a fastest trajectory, along the bound, instead of none)
                let (xs, vs) = (dir * x, dir * v);
                let (bound, v_max) = if dir > 0.0 {
                    (x_hi, v_hi)
                } else {
                    (-x_lo, -v_lo)
                };
                let (a_up, a_down) = if dir > 0.0 {
                    (a_hi, a_lo)
                } else {
                    (-a_lo, -a_hi)
                };
                let top = a_up.min((v_max - vs) / dt).max(a_down);
                let stops = |a: f64| {
                    let (x1, v1) = (xs + dt * vs + 0.5 * dt * dt * a, vs + dt * a);
                    let run_out = if v1 <= 0.0 {
                        0.0
                    } else if a_down < 0.0 {
                        v1 * dt + v1 * v1 / (-2.0 * a_down)
                    } else {
                        f64::INFINITY
                    };
                    x1 + run_out <= bound
                };
                let a = if stops(top) {
                    top
                } else if !stops(a_down) {
                    a_down // cannot stop in time whatever it does: brake as hard as allowed
                } else {
                    // the largest acceleration that still stops in time, by bisection
                    let (mut lo, mut hi) = (a_down, top);
                    for _ in 0..BISECTIONS {
                        let mid = 0.5 * (lo + hi);
                        if stops(mid) {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    lo
                };
                dir * a
            }
        };
        acc[k] = a;
        if k + 1 < p {
            x += dt * v + 0.5 * dt * dt * a;
            v += dt * a;
            x_out[k + 1] = x;
            ok &= x >= x_lo && x <= x_hi;
        }
    }
    ok
}

/// Bisection steps of [`extreme`]'s braking-aware acceleration (to ~1e-12 of the range).
const BISECTIONS: usize = 48;

/// splitmix64: a tiny deterministic generator, mirrored bit for bit by the NumPy twin.
#[inline]
pub fn next_u64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform draw in [0, 1) from [`next_u64`] (53 bits).
#[inline]
pub fn uniform(state: &mut u64) -> f64 {
    (next_u64(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// Per axis, the mix λ ∈ [0, 1] of the two extremes (angle = (1 − λ)·lo + λ·hi at every step,
/// the dynamics being linear) that reaches the angle nearest object `j` at step `k`.
fn segment_mix(
    g: &GreedyInput,
    ext_x: &[[Vec<f64>; 2]; 2],
    i: usize,
    j: usize,
    k: usize,
) -> [f64; 2] {
    let Dims { n, p, .. } = g.dims;
    let t = (i * n + j) * p + k;
    let mut mix = [0.5; 2];
    for (axis, lam) in mix.iter_mut().enumerate() {
        let (lo, hi) = (ext_x[axis][0][k], ext_x[axis][1][k]);
        if hi > lo {
            let target = g.angles[2 * t + axis].clamp(lo, hi);
            *lam = ((target - lo) / (hi - lo)).clamp(0.0, 1.0);
        }
    }
    mix
}

/// What the segment from `k0` to `k` with `mix` earns besides its target `j`: each other object
/// that still pays and that the camera has in view at some step of (k0, k], at its best such
/// step (objects in increasing order, so the sum is reproducible). With `passed`, those objects
/// are collected there.
#[allow(clippy::too_many_arguments)]
fn passing_gain(
    g: &GreedyInput,
    ext_x: &[[Vec<f64>; 2]; 2],
    paid: &[usize],
    i: usize,
    j: usize,
    k0: usize,
    k: usize,
    mix: [f64; 2],
    mut passed: Option<&mut Vec<usize>>,
) -> f64 {
    let Dims { n, p, .. } = g.dims;
    if let Some(list) = passed.as_mut() {
        list.clear();
    }
    let mut total = 0.0;
    for jj in 0..n {
        if jj == j || paid[jj] > 0 {
            continue;
        }
        let mut best = 0.0f64;
        for kk in (k0 + 1)..=k {
            let t = (i * n + jj) * p + kk;
            if !g.allowed[t] {
                continue;
            }
            let mut inside = true;
            for (axis, lam) in mix.iter().enumerate() {
                let (lo, hi) = (ext_x[axis][0][kk], ext_x[axis][1][kk]);
                let x = (1.0 - lam) * lo + lam * hi; // exact at either extreme
                inside &= (g.angles[2 * t + axis] - x).abs() <= g.half[2 * t + axis];
            }
            if inside {
                best = best.max(g.weights[jj * p + kk]);
            }
        }
        if best > 0.0 {
            total += best;
            if let Some(list) = passed.as_mut() {
                list.push(jj);
            }
        }
    }
    total
}

/// The best of a deterministic greedy pass (`g`'s settings) and `restarts` randomised ones
/// (GRASP: each pick uniformly among the looks scoring within `alpha` of the best, a random
/// wait penalty in [0, 0.4) and camera order). Returns the accelerations (m, p, 2) flat and the
/// weight the plan's targeted looks earn. The restarts stop early once `max_seconds` of wall time
/// have passed (the deterministic pass always runs), so a caller with a deadline stays on time.
pub fn greedy_best(
    g: &GreedyInput,
    restarts: usize,
    alpha: f64,
    seed: u64,
    max_seconds: f64,
) -> (Vec<f64>, f64) {
    let started = std::time::Instant::now();
    let mut best = greedy_plan(g, g.wait_penalty, g.reverse, None);
    let mut state = seed;
    for _ in 0..restarts {
        if started.elapsed().as_secs_f64() > max_seconds {
            break;
        }
        let penalty = 0.4 * uniform(&mut state);
        let reverse = uniform(&mut state) < 0.5;
        let cand = greedy_plan(g, penalty, reverse, Some((&mut state, alpha)));
        if cand.1 > best.1 {
            best = cand;
        }
    }
    best
}

/// One greedy pass: accelerations (m, p, 2) flat and the weight its segments earn (targeted looks
/// and the objects passed over on the way).
pub fn greedy_plan(
    g: &GreedyInput,
    wait_penalty: f64,
    reverse: bool,
    mut random: Option<(&mut u64, f64)>,
) -> (Vec<f64>, f64) {
    let Dims { m, n, p } = g.dims;
    let dt = g.dt;
    let mut earned = 0.0;
    let mut candidates: Vec<(f64, usize, usize)> = Vec::with_capacity(n);
    let mut out = vec![0.0; m * p * 2];
    let mut paid = vec![0usize; n];
    let mut passed: Vec<usize> = Vec::with_capacity(n);
    let mut tmp_acc = vec![0.0; p];
    let mut tmp_x = vec![0.0; p];
    for step in 0..m {
        let i = if reverse { m - 1 - step } else { step };
        let lim = |axis: usize| g.limits(i, axis);
        let ini = |q: usize, axis: usize| g.current(i, axis)[q];
        let mut x = [ini(ANGLE, 0), ini(ANGLE, 1)];
        let mut v = [ini(RATE, 0), ini(RATE, 1)];
        let mut k0 = 0usize;
        let acc = &mut out[i * p * 2..(i + 1) * p * 2];
        // extremes per axis from the current segment start: [axis][side] -> (acc, x) series
        let mut ext_acc = [[vec![0.0; p], vec![0.0; p]], [vec![0.0; p], vec![0.0; p]]];
        let mut ext_x = [[vec![0.0; p], vec![0.0; p]], [vec![0.0; p], vec![0.0; p]]];
        loop {
            let mut ok = [[true; 2]; 2];
            for axis in 0..2 {
                let a_fixed = (k0 == 0).then(|| ini(ACCEL, axis));
                for (side, dir) in [(0usize, -1.0f64), (1, 1.0)] {
                    ok[axis][side] = extreme(
                        dir,
                        x[axis],
                        v[axis],
                        a_fixed,
                        k0,
                        p,
                        dt,
                        lim(axis),
                        &mut tmp_acc,
                        &mut tmp_x,
                    );
                    ext_acc[axis][side][k0..].copy_from_slice(&tmp_acc[k0..]);
                    ext_x[axis][side][k0..].copy_from_slice(&tmp_x[k0..]);
                }
            }
            if !(ok[0][0] && ok[0][1] && ok[1][0] && ok[1][1]) {
                break; // near an angle bound: stop steering, brake below
            }
            // candidate looks: each object's earliest reachable step, scored by what the segment
            // there earns (the look, plus every unpaid object the camera passes over on the way)
            // per step waited
            candidates.clear();
            for j in 0..n {
                if paid[j] > 0 {
                    continue;
                }
                for k in (k0 + 1)..p {
                    let t = (i * n + j) * p + k;
                    if !g.allowed[t] {
                        continue;
                    }
                    let mut reachable = true;
                    for axis in 0..2 {
                        let (o, h) = (g.angles[2 * t + axis], g.half[2 * t + axis]);
                        let (lo, hi) = (ext_x[axis][0][k], ext_x[axis][1][k]);
                        reachable &= o - h <= hi && o + h >= lo;
                    }
                    if !reachable {
                        continue;
                    }
                    candidates.push((
                        g.weights[j * p + k] / (1.0 + wait_penalty * (k - k0) as f64),
                        j,
                        k,
                    ));
                    break; // the earliest reachable step of j is its best for this camera
                }
            }
            if candidates.is_empty() {
                break;
            }
            // The objects passed over are counted for the best few looks only (O(n·p) each).
            candidates.sort_by(|a, b| b.0.total_cmp(&a.0)); // stable: ties keep object order
            candidates.truncate(PASSING_CANDIDATES);
            for cand in candidates.iter_mut() {
                let (j, k) = (cand.1, cand.2);
                let mix = segment_mix(g, &ext_x, i, j, k);
                let gain =
                    g.weights[j * p + k] + passing_gain(g, &ext_x, &paid, i, j, k0, k, mix, None);
                cand.0 = gain / (1.0 + wait_penalty * (k - k0) as f64);
            }
            let mut top = 0;
            for (c, cand) in candidates.iter().enumerate() {
                if cand.0 > candidates[top].0 {
                    top = c;
                }
            }
            if let Some((state, alpha)) = random.as_mut() {
                let threshold = (1.0 - *alpha) * candidates[top].0;
                let good = candidates.iter().filter(|c| c.0 >= threshold).count();
                let pick = ((uniform(state) * good as f64) as usize).min(good - 1);
                top = candidates
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.0 >= threshold)
                    .nth(pick)
                    .map_or(top, |(c, _)| c);
            }
            let (_, j, kk) = candidates[top];
            let mix = segment_mix(g, &ext_x, i, j, kk);
            earned += g.weights[j * p + kk]
                + passing_gain(g, &ext_x, &paid, i, j, k0, kk, mix, Some(&mut passed));
            for &jj in &passed {
                paid[jj] += 1;
            }
            // steer to the reachable angle nearest the object at step kk, axis by axis
            for axis in 0..2 {
                let lam = mix[axis];
                let (mut xa, mut va) = (x[axis], v[axis]);
                for k in k0..kk {
                    let a = lam * ext_acc[axis][1][k] + (1.0 - lam) * ext_acc[axis][0][k];
                    acc[2 * k + axis] = a;
                    xa += dt * va + 0.5 * dt * dt * a;
                    va += dt * a;
                }
                x[axis] = xa;
                v[axis] = va;
            }
            paid[j] += 1;
            k0 = kk;
        }
        // brake for the rest of the horizon
        for axis in 0..2 {
            let l = lim(axis);
            let mut va = v[axis];
            for k in k0..p {
                let a = if k == 0 {
                    ini(ACCEL, axis)
                } else {
                    (-va / dt).clamp(l[ACCEL][0], l[ACCEL][1])
                };
                acc[2 * k + axis] = a;
                va += dt * a;
            }
        }
    }
    (out, earned)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// One camera at rest at angle 0, objects standing still at fixed (phi, theta); views ±0.1.
    #[allow(clippy::too_many_arguments)] // one argument per array of the kernel's input
    pub(crate) fn input<'a>(
        angles: &'a [f64],
        allowed: &'a [bool],
        half: &'a [f64],
        weights: &'a [f64],
        bounds: &'a [f64],
        initial: &'a [f64],
        n: usize,
        p: usize,
    ) -> GreedyInput<'a> {
        GreedyInput {
            looks: LookInputs {
                dims: Dims { m: 1, n, p },
                dt: 0.02,
                angles,
                allowed,
                half,
                weights,
                bounds,
                initial,
            },
            wait_penalty: 0.1,
            reverse: false,
        }
    }

    /// angles, allowed, half, weights, bounds, initial: the arrays of [`input`].
    pub(crate) type Fixture = (Vec<f64>, Vec<bool>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

    pub(crate) fn fixture(objects: &[(f64, f64)], p: usize) -> Fixture {
        let n = objects.len();
        let mut angles = vec![0.0; n * p * 2];
        for (j, &(phi, theta)) in objects.iter().enumerate() {
            for k in 0..p {
                angles[(j * p + k) * 2] = phi;
                angles[(j * p + k) * 2 + 1] = theta;
            }
        }
        let mut bounds = vec![0.0; 3 * 2 * 2];
        for (q, lim) in [(ANGLE, 15.0), (RATE, 10.0), (ACCEL, 100.0)] {
            for axis in 0..2 {
                bounds[(q * 2 + axis) * 2] = -lim;
                bounds[(q * 2 + axis) * 2 + 1] = lim;
            }
        }
        (
            angles,
            vec![true; n * p],
            vec![0.1; n * p * 2],
            vec![1.0; n * p],
            bounds,
            vec![0.0; 3 * 2],
        )
    }

    #[test]
    fn objects_passed_over_are_earned_and_paid_once() {
        // on the way to the object at 0.5 the camera passes the one at 0.3: one segment earns
        // both, and the passed object is not targeted again (that would earn 3)
        let p = 20;
        let (a, al, h, w, b, ini) = fixture(&[(0.3, 0.0), (0.5, 0.0)], p);
        let g = input(&a, &al, &h, &w, &b, &ini, 2, p);
        let (_, earned) = greedy_plan(&g, 0.1, false, None);
        assert_eq!(earned, 2.0);
        // apart, each needs its own segment (and time to turn) and both are still earned once
        let p = 40;
        let (a, al, h, w, b, ini) = fixture(&[(0.5, 0.0), (-0.5, 0.3)], p);
        let g = input(&a, &al, &h, &w, &b, &ini, 2, p);
        let (acc, earned) = greedy_plan(&g, 0.1, false, None);
        assert_eq!(earned, 2.0);
        assert!(acc.iter().all(|v| v.abs() <= 100.0));
    }

    #[test]
    fn a_sweep_through_several_objects_beats_the_nearest_single_one() {
        // a near object off the line, and three in a row farther out along phi: the segment to
        // the farthest of the row passes the other two, so it is chosen first
        let p = 30;
        let (a, al, h, w, b, ini) = fixture(&[(0.0, 0.25), (0.3, 0.0), (0.6, 0.0), (0.9, 0.0)], p);
        let g = input(&a, &al, &h, &w, &b, &ini, 4, p);
        let (_, earned) = greedy_plan(&g, 0.1, false, None);
        assert!(earned >= 3.0, "earned {earned}");
        let (passed_best, _) = {
            let paid = vec![0usize; 4];
            let mut ext_x = [[vec![0.0; p], vec![0.0; p]], [vec![0.0; p], vec![0.0; p]]];
            let (mut acc, mut x) = (vec![0.0; p], vec![0.0; p]);
            for axis in 0..2 {
                let lim = [[-15.0, 15.0], [-10.0, 10.0], [-100.0, 100.0]];
                for (side, dir) in [(0usize, -1.0f64), (1, 1.0)] {
                    assert!(extreme(
                        dir,
                        0.0,
                        0.0,
                        Some(0.0),
                        0,
                        p,
                        0.02,
                        lim,
                        &mut acc,
                        &mut x
                    ));
                    ext_x[axis][side].copy_from_slice(&x);
                }
            }
            let mix = segment_mix(&g, &ext_x, 0, 3, 25);
            let mut list = Vec::new();
            (
                passing_gain(&g, &ext_x, &paid, 0, 3, 0, 25, mix, Some(&mut list)),
                list,
            )
        };
        assert_eq!(passed_best, 2.0); // objects 1 and 2 lie on the way to object 3
    }

    #[test]
    fn a_camera_near_its_angle_bound_still_plans_and_stays_inside() {
        // at rest 0.5 rad from the +15 bound: accelerating flat out toward it for the whole
        // horizon would cross it, so the fastest trajectory brakes in time
        let p = 30;
        let (a, al, h, w, b, mut ini) = fixture(&[(0.0, 13.0), (0.0, 14.8)], p);
        ini[(ANGLE * 2) + 1] = 14.5;
        let g = input(&a, &al, &h, &w, &b, &ini, 2, p);
        let (acc, earned) = greedy_plan(&g, 0.1, false, None);
        assert_eq!(earned, 2.0);
        let (mut x, mut v) = (14.5f64, 0.0f64);
        for k in 0..p - 1 {
            let a = acc[2 * k + 1];
            x += 0.02 * v + 0.5 * 0.02 * 0.02 * a;
            v += 0.02 * a;
            assert!(
                (-15.0..=15.0).contains(&x) && v.abs() <= 10.0 + 1e-9,
                "step {k}: x {x}, v {v}"
            );
        }
        // and the extreme toward the bound never crosses it
        let (mut acc1, mut x1) = (vec![0.0; p], vec![0.0; p]);
        let lim = [[-15.0, 15.0], [-10.0, 10.0], [-100.0, 100.0]];
        assert!(extreme(
            1.0, 14.5, 5.0, None, 0, p, 0.02, lim, &mut acc1, &mut x1
        ));
        assert!(x1.iter().all(|&x| x <= 15.0));
        assert!(x1[p - 1] > 14.9); // and gets close to it
    }
}
