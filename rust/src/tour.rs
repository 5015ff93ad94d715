//! A tour of the cameras across planning cycles (docs/method.md §9).
//!
//! One planning cycle sees 30 steps; an object that falls due (its forecast λ_max passes the
//! threshold) after them, but that only a camera leaving now reaches in time, is invisible to it.
//! The tour schedules the cameras' next T (100) steps as one sequence of visits per camera: the
//! objects in the order they fall due, each by the camera that reaches it first, then an or-opt
//! search that moves one object at a time to the place, in any camera's sequence, that lowers the
//! summed lateness (steps past due) most. The caller boosts the weights of the objects the tour
//! reaches within the plan's horizon; the plan itself still comes from the one-cycle planner, so
//! the tour needs no kinematic validity of its own, only honest slew times.
//!
//! A slew is timed per axis on the rate and acceleration limits, from the camera's current rate
//! through the object at speed (a camera need not stop to see an object for one step: the final
//! rate is free), to within a tolerance of the object's angle; the slower axis decides. The
//! object's angles are taken where the camera will meet it (two fixed-point passes).
//!
//! Scalar arithmetic throughout, in the order of the Python twin (`camcoord_rs._numpy.tour`),
//! so both return the same tour.

use std::f64::consts::PI;

use crate::geometry::{Dims, TWO_PI};

/// Camera `i`'s limits for the tour: per axis (elevation, azimuth) the largest rate and
/// acceleration it can use in either direction, and how close to an object's angle a slew must
/// come.
#[derive(Clone, Copy, Debug)]
pub struct TourCamera {
    pub rate: [f64; 2],
    pub acc: [f64; 2],
    pub tol: [f64; 2],
}

/// Inputs of [`tour_arrivals`]; flat C-ordered slices.
pub struct TourInput<'a> {
    /// m cameras, n objects, and the tour's steps T as `p`.
    pub dims: Dims,
    /// (m, n, T, 2) every object's local angles from every camera at every step (azimuth
    /// unwrapped, as the planner's models take them).
    pub angles: &'a [f64],
    /// (n,) the step each object falls due (T or more: not within the tour).
    pub due: &'a [i64],
    /// (n,) the objects the tour visits.
    pub todo: &'a [bool],
    /// (m, 2) every camera's angles and (m, 2) rates now.
    pub start_angles: &'a [f64],
    pub start_rates: &'a [f64],
    pub cameras: &'a [TourCamera],
    pub dt: f64,
    /// Or-opt passes over the objects (0: the deadline order only).
    pub sweeps: usize,
}

/// A camera's angles and rates (per axis).
type AxisState = ([f64; 2], [f64; 2]);

/// Time (s) for one axis to come within `tol` of a displacement `d` from rate `v0`, at full speed
/// through it, and the axis's rate on arrival.
pub fn axis_time(d: f64, v0: f64, rate: f64, acc: f64, tol: f64) -> (f64, f64) {
    if d.abs() <= tol {
        return (0.0, v0);
    }
    let sign = if d > 0.0 { 1.0 } else { -1.0 };
    let mut d = d.abs() - tol;
    let mut v0 = (sign * v0).min(rate).max(-rate);
    let mut t0 = 0.0;
    if v0 < 0.0 {
        // moving away: stop first, then the way back is longer
        t0 = -v0 / acc;
        d += v0 * v0 / (2.0 * acc);
        v0 = 0.0;
    }
    let s1 = (rate * rate - v0 * v0) / (2.0 * acc);
    if s1 >= d {
        let v = (v0 * v0 + 2.0 * acc * d).sqrt();
        return (t0 + (v - v0) / acc, sign * v);
    }
    (t0 + (rate - v0) / acc + (d - s1) / rate, sign * rate)
}

struct Tour<'a> {
    input: &'a TourInput<'a>,
}

impl Tour<'_> {
    fn track(&self, i: usize, j: usize, k: usize) -> [f64; 2] {
        let at = ((i * self.input.dims.n + j) * self.input.dims.p + k) * 2;
        [self.input.angles[at], self.input.angles[at + 1]]
    }

    /// Steps of camera `i`'s slew from `state` to angles `to`, and its state on arrival.
    fn leg(&self, i: usize, state: &AxisState, to: [f64; 2]) -> (i64, AxisState) {
        let cam = &self.input.cameras[i];
        let mut worst = 0.0f64;
        let mut rates = [0.0; 2];
        for a in 0..2 {
            let mut d = to[a] - state.0[a];
            if a == 1 {
                d = (d + PI).rem_euclid(TWO_PI) - PI;
            }
            let (t, v) = axis_time(d, state.1[a], cam.rate[a], cam.acc[a], cam.tol[a]);
            worst = worst.max(t);
            rates[a] = v;
        }
        ((worst / self.input.dt - 1e-9).ceil() as i64, (to, rates))
    }

    /// Step at which camera `i`, free at step `t` in `state`, meets object `j` (its angles
    /// taken where the camera will meet it: two passes), and its state then.
    fn arrive(&self, i: usize, t: i64, state: &AxisState, j: usize) -> (i64, AxisState) {
        let last = self.input.dims.p as i64 - 1;
        let at = |k: i64| self.track(i, j, k.min(last) as usize);
        let mut k = t.min(last);
        for _ in 0..2 {
            k = (t + self.leg(i, state, at(k)).0).min(last);
        }
        let (s, after) = self.leg(i, state, at(k));
        let arrive = t + s;
        (arrive, (at(arrive), after.1))
    }

    fn start(&self, i: usize) -> AxisState {
        let (a, r) = (self.input.start_angles, self.input.start_rates);
        ([a[2 * i], a[2 * i + 1]], [r[2 * i], r[2 * i + 1]])
    }

    /// Arrival steps of camera `i` along `seq` and the lateness they sum to (steps past due,
    /// plus a thousandth of every arrival: then the earlier the better).
    fn timed(&self, i: usize, seq: &[usize]) -> (Vec<i64>, f64) {
        let (mut t, mut state, mut late) = (0i64, self.start(i), 0.0f64);
        let mut out = Vec::with_capacity(seq.len());
        for &j in seq {
            let (arrive, after) = self.arrive(i, t, &state, j);
            state = after;
            out.push(arrive);
            late += (arrive - self.input.due[j]).max(0) as f64 + 1e-3 * arrive as f64;
            t = arrive + 1;
        }
        (out, late)
    }

    /// The objects to visit, earliest due first, each by the camera there first.
    fn deadline_order(&self) -> Vec<Vec<usize>> {
        let m = self.input.dims.m;
        let steps = self.input.dims.p as i64;
        let mut order: Vec<usize> = (0..self.input.dims.n)
            .filter(|&j| self.input.todo[j])
            .collect();
        order.sort_by_key(|&j| self.input.due[j]); // stable: ties by index
        let mut free = vec![0i64; m];
        let mut state: Vec<AxisState> = (0..m).map(|i| self.start(i)).collect();
        let mut seqs = vec![Vec::new(); m];
        for j in order {
            if free.iter().all(|&f| f >= steps) {
                break;
            }
            let met: Vec<(i64, AxisState)> = (0..m)
                .map(|i| self.arrive(i, free[i], &state[i], j))
                .collect();
            let mut i = 0;
            for c in 1..m {
                if met[c].0 < met[i].0 {
                    i = c;
                }
            }
            seqs[i].push(j);
            free[i] = met[i].0 + 1;
            state[i] = met[i].1;
        }
        seqs
    }

    /// Or-opt on the cameras' sequences: move one object at a time to the place (in any camera's
    /// sequence) that lowers the summed lateness most, `sweeps` passes over the objects.
    fn improve(&self, seqs: &mut [Vec<usize>]) {
        let m = self.input.dims.m;
        let mut cost: Vec<f64> = (0..m).map(|i| self.timed(i, &seqs[i]).1).collect();
        for _ in 0..self.input.sweeps {
            let mut moved = false;
            let objects: Vec<usize> = seqs.iter().flatten().copied().collect();
            for x in objects {
                let src = seqs
                    .iter()
                    .position(|s| s.contains(&x))
                    .expect("every object is in one sequence");
                let without: Vec<usize> = seqs[src].iter().copied().filter(|&j| j != x).collect();
                let base = self.timed(src, &without).1;
                let mut best = (cost[src], None::<(usize, Vec<usize>, f64)>); // x where it is
                for dst in 0..m {
                    let rest = if dst == src { &without } else { &seqs[dst] };
                    for pos in 0..=rest.len() {
                        let mut trial = Vec::with_capacity(rest.len() + 1);
                        trial.extend_from_slice(&rest[..pos]);
                        trial.push(x);
                        trial.extend_from_slice(&rest[pos..]);
                        let c = self.timed(dst, &trial).1;
                        // against src's cost now: src and dst after the move, less dst's cost now
                        let total = if dst == src { c } else { c + base - cost[dst] };
                        if total < best.0 - 1e-9 {
                            best = (total, Some((dst, trial, c)));
                        }
                    }
                }
                if let Some((dst, trial, c)) = best.1 {
                    if dst != src {
                        seqs[src] = without;
                        cost[src] = base;
                    }
                    seqs[dst] = trial;
                    cost[dst] = c;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
    }
}

/// (n,) the step at which the tour reaches each object, −1 for the objects it does not visit
/// (not `todo`, or left over once every camera's sequence runs past the tour's steps).
pub fn tour_arrivals(input: &TourInput) -> Vec<i64> {
    let tour = Tour { input };
    let mut seqs = tour.deadline_order();
    if input.sweeps > 0 {
        tour.improve(&mut seqs);
    }
    let mut reach = vec![-1i64; input.dims.n];
    for (i, seq) in seqs.iter().enumerate() {
        for (&j, t) in seq.iter().zip(tour.timed(i, seq).0) {
            reach[j] = t;
        }
    }
    reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The time, in whole steps of length `h`, in which an axis with these limits, starting at
    /// rate `v0`, gets within `tol` of `d` (full acceleration toward the target, rate clamped):
    /// a brute-force check of `axis_time`. A step that carries the axis across `d` arrives
    /// within it: with a band narrower than one step's travel (`tol` 0 among them) the steps
    /// would jump over the band back and forth for ever (`tol` 0 among them).
    fn simulated_time(d: f64, v0: f64, rate: f64, acc: f64, tol: f64, h: f64) -> f64 {
        let (mut x, mut v, mut t) = (0.0f64, v0.clamp(-rate, rate), 0.0);
        while (d - x).abs() > tol {
            let dir = if d > x { 1.0 } else { -1.0 };
            let v1 = (v + dir * acc * h).clamp(-rate, rate);
            let x1 = x + 0.5 * (v + v1) * h;
            t += h;
            if (d - x) * (d - x1) <= 0.0 {
                break;
            }
            (x, v) = (x1, v1);
            assert!(t < 100.0, "no arrival");
        }
        t
    }

    #[test]
    fn the_simulated_time_arrives_on_a_band_narrower_than_a_step() {
        // a case proptest drew and shrank: without the crossing test the simulation never arrived
        let (d, rate, acc) = (2.6756436691805807, 6.089022332076527, 5.0);
        let v0 = -0.8508744874160681 * rate;
        let (t, _) = axis_time(d, v0, rate, acc, 0.0);
        let h = 1e-4;
        assert!((t - simulated_time(d, v0, rate, acc, 0.0, h)).abs() <= 2.0 * h);
    }

    proptest! {
        #![proptest_config(crate::fuzz::suite_config())]

        /// Flat out toward the target (the fly-by, final rate free) is the fastest way there: the
        /// closed form agrees with a fine simulation of it.
        #[test]
        fn axis_time_is_the_flat_out_time(d in -6.0f64..6.0, v0 in -1.0f64..1.0,
                                          rate in 0.5f64..10.0, acc in 5.0f64..100.0, tol in 0.0f64..0.3) {
            let v0 = v0 * rate;
            let (t, v) = axis_time(d, v0, rate, acc, tol);
            let h = 1e-4;
            let sim = simulated_time(d, v0, rate, acc, tol, h);
            prop_assert!((t - sim).abs() <= 2.0 * h, "closed form {t}, simulated {sim}");
            prop_assert!(v.abs() <= rate + 1e-12);
            if d.abs() > tol {
                prop_assert!(v * d >= 0.0, "arrives moving toward the target");
            }
        }
    }

    /// Objects standing still at the given (elevation, azimuth) angles for `steps` steps.
    fn still(m: usize, objects: &[[f64; 2]], steps: usize) -> Vec<f64> {
        let mut out = Vec::new();
        for _ in 0..m {
            for o in objects {
                for _ in 0..steps {
                    out.extend_from_slice(o);
                }
            }
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    fn input<'a>(
        angles: &'a [f64],
        due: &'a [i64],
        todo: &'a [bool],
        start: &'a [f64],
        rates: &'a [f64],
        cams: &'a [TourCamera],
        m: usize,
        steps: usize,
        sweeps: usize,
    ) -> TourInput<'a> {
        TourInput {
            dims: Dims {
                m,
                n: due.len(),
                p: steps,
            },
            angles,
            due,
            todo,
            start_angles: start,
            start_rates: rates,
            cameras: cams,
            dt: 0.02,
            sweeps,
        }
    }

    const CAM: TourCamera = TourCamera {
        rate: [10.0, 10.0],
        acc: [100.0, 100.0],
        tol: [0.065, 0.065],
    };

    #[test]
    fn one_camera_visits_in_deadline_order_and_skips_what_is_not_to_do() {
        let objects = [[0.5, 0.0], [1.0, 0.0], [0.0, 0.0]];
        let angles = still(1, &objects, 100);
        let (due, todo) = ([40, 20, 0], [true, true, false]);
        let (start, rates) = ([0.0, 0.0], [0.0, 0.0]);
        let cams = [CAM];
        let reach = tour_arrivals(&input(
            &angles, &due, &todo, &start, &rates, &cams, 1, 100, 0,
        ));
        assert_eq!(reach[2], -1);
        assert!(reach[1] < reach[0], "object 1 falls due first: {reach:?}");
        // flat out to 1.0 rad (less the tolerance): accelerate 0.1 s to 10 rad/s (0.5 rad), then
        // 0.435 rad at 10 rad/s: 0.1435 s, 8 steps
        assert_eq!(reach[1], 8);
    }

    #[test]
    fn the_search_mends_a_deadline_order_that_zigzags() {
        // the deadlines alternate sides: the deadline order slews 0 → +1 → −1 → +1.1, the search
        // takes the two on the same side first
        let objects = [[1.0, 0.0], [-1.0, 0.0], [1.1, 0.0]];
        let angles = still(1, &objects, 100);
        let (due, todo) = ([8, 9, 10], [true; 3]);
        let (start, rates) = ([0.0, 0.0], [0.0, 0.0]);
        let cams = [CAM];
        let plain = tour_arrivals(&input(
            &angles, &due, &todo, &start, &rates, &cams, 1, 100, 0,
        ));
        let searched = tour_arrivals(&input(
            &angles, &due, &todo, &start, &rates, &cams, 1, 100, 2,
        ));
        let late = |r: &[i64]| -> i64 { r.iter().zip(due).map(|(&t, d)| (t - d).max(0)).sum() };
        assert!(plain[0] < plain[1] && plain[1] < plain[2], "{plain:?}");
        assert!(searched[2] < searched[1], "{searched:?}");
        assert!(late(&searched) < late(&plain), "{searched:?} vs {plain:?}");
    }

    #[test]
    fn two_cameras_split_the_objects_by_who_is_there_first() {
        let objects = [[0.1, 0.0], [1.9, 0.0], [0.3, 0.0], [2.1, 0.0]];
        let angles = still(2, &objects, 100);
        let (due, todo) = ([5, 5, 6, 6], [true; 4]);
        let (start, rates) = ([0.0, 0.0, 2.0, 0.0], [0.0; 4]);
        let cams = [CAM, CAM];
        for sweeps in [0, 2] {
            let reach = tour_arrivals(&input(
                &angles, &due, &todo, &start, &rates, &cams, 2, 100, sweeps,
            ));
            // each object is within 0.3 rad of one camera, so each camera takes its two, by step 10
            // (camera 1 has to turn back for the second); one camera taking all four would need
            // more than 15 steps for the far pair
            assert!(reach.iter().all(|&t| (0..=10).contains(&t)), "{reach:?}");
        }
    }

    #[test]
    fn no_objects_no_cameras_past_the_tour() {
        let cams = [CAM];
        let reach = tour_arrivals(&input(
            &[],
            &[],
            &[],
            &[0.0, 0.0],
            &[0.0, 0.0],
            &cams,
            1,
            10,
            2,
        ));
        assert!(reach.is_empty());
        // ten objects far apart in 5 steps: the first visit already runs past the tour
        let objects: Vec<[f64; 2]> = (0..10).map(|j| [3.0 * (j as f64 + 1.0), 0.0]).collect();
        let angles = still(1, &objects, 5);
        let due = [0i64; 10];
        let reach = tour_arrivals(&input(
            &angles,
            &due,
            &[true; 10],
            &[0.0, 0.0],
            &[0.0, 0.0],
            &cams,
            1,
            5,
            0,
        ));
        assert_eq!(reach.iter().filter(|&&t| t >= 0).count(), 1, "{reach:?}");
    }
}
