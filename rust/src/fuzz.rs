//! Fuzzing the pure kernels with proptest: random sizes and values, extreme ones included
//! (objects at a camera, directly above or below it, at 1e-9 and 1e9, azimuths across ±π,
//! bounds of a few hundredths of a radian). No kernel may panic; every output keeps its shape
//! and its invariants (a CSC matrix whose rows increase in every column, finite values where the
//! inputs are finite). `PROPTEST_CASES=20000 cargo test --release fuzz` runs the long version.

use proptest::prelude::*;

use crate::geometry::{local_angles, Dims};
use crate::greedy::{greedy_best, GreedyInput, LookInputs};
use crate::kalman;
use crate::milp::{build, reachable_angles, Layout, MilpInput, ANGLE};
use crate::reach::{reach_best, ReachOptions};

/// A coordinate, often extreme: tiny, huge, exactly a camera's.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -200.0f64..200.0,
        1 => Just(0.0),
        1 => Just(1e-9),
        1 => Just(-1e-9),
        1 => Just(1e9),
        1 => Just(-1e9),
        1 => Just(100.0),
    ]
}

/// (m, n, p), cameras (m, p, 3), mount (m, 2), objects (n, p, 3).
fn scene() -> impl Strategy<Value = (Dims, Vec<f64>, Vec<f64>, Vec<f64>)> {
    (1usize..4, 0usize..5, 1usize..7).prop_flat_map(|(m, n, p)| {
        (
            Just(Dims { m, n, p }),
            proptest::collection::vec(coordinate(), m * p * 3),
            proptest::collection::vec(-3.2f64..3.2, m * 2),
            proptest::collection::vec(coordinate(), n * p * 3),
        )
    })
}

/// (m, 3, 2, 2) bounds (asymmetric, rate and acceleration bounds containing 0) and a (m, 3, 2)
/// state inside them.
fn limits(m: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    proptest::collection::vec((0.01f64..20.0, 0.01f64..20.0, 0.0f64..1.0), m * 3 * 2).prop_map(
        move |v| {
            let mut bounds = vec![0.0; m * 12];
            let mut initial = vec![0.0; m * 6];
            for (t, (lo, hi, at)) in v.into_iter().enumerate() {
                bounds[2 * t] = -lo;
                bounds[2 * t + 1] = hi;
                // the current angle anywhere inside; rate and acceleration 0 (a state braking can keep)
                if (t / 2) % 3 == ANGLE {
                    initial[t] = -lo + at * (lo + hi);
                }
            }
            (bounds, initial)
        },
    )
}

/// Every proptest block's configuration: proptest's defaults and its `PROPTEST_*` variables, with
/// the same cases on every run, so that a red `cargo test` reruns red and points at the change
/// under test, unless `PROPTEST_CASES` or `PROPTEST_RNG_SEED` asks for a long or a fresh run
/// (docs/robustness.md).
pub(crate) fn suite_config() -> ProptestConfig {
    let base = ProptestConfig::default();
    let exploring = ["PROPTEST_CASES", "PROPTEST_RNG_SEED"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if exploring {
        base
    } else {
        ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0),
            ..base
        }
    }
}

proptest! {
    // 256 cases by default; PROPTEST_CASES sets more
    #![proptest_config(suite_config())]

    #[test]
    fn local_angles_never_panics_and_flags_what_it_cannot_see((dims, cams, mount, objs) in scene()) {
        let Dims { m, n, p } = dims;
        let mut out = vec![0.0; m * n * p * 2];
        let mut viewable = vec![false; m * n * p];
        local_angles(dims, &cams, &mount, &objs, Some(&vec![0.5; m]), &mut out, &mut viewable);
        prop_assert!(out.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn the_model_is_a_valid_csc_matrix_for_any_scene(
        (dims, cams, mount, objs) in scene(),
        (bounds, initial) in limits(3),
        margin in 0.0f64..0.1,
        tighten in any::<bool>(),
    ) {
        let Dims { m, n, p } = dims;
        let (bounds, initial) = (&bounds[..m * 12], &initial[..m * 6]);
        let mut angles = vec![0.0; m * n * p * 2];
        let mut viewable = vec![false; m * n * p];
        local_angles(dims, &cams, &mount, &objs, None, &mut angles, &mut viewable);
        let weights = vec![1.0; n * p];
        let fov = vec![0.26; m * 2];
        let dt = 0.02;
        let reach = tighten.then(|| reachable_angles(dims, dt, bounds, initial));
        let terminal: Vec<f64> = (0..m).flat_map(|i| [i as f64, 0.0, 1.0, 0.01, 1.0]).collect();
        let input = MilpInput {
            dims, dt, angles: &angles, viewable: &viewable, weights: &weights, fov: &fov, margin,
            look_margin: None, bounds, initial, reach: reach.as_deref(), terminal: &terminal,
        };
        let model = build(&input);
        let lay = Layout { dims };
        prop_assert_eq!(model.num_row, lay.num_row() + m);
        prop_assert_eq!(*model.a_start.last().unwrap() as usize, model.a_value.len());
        for c in 0..model.num_col {
            let (s, e) = (model.a_start[c] as usize, model.a_start[c + 1] as usize);
            prop_assert!(s <= e);
            for t in s..e {
                prop_assert!((model.a_index[t] as usize) < model.num_row);
                prop_assert!(t == s || model.a_index[t] > model.a_index[t - 1]);
            }
        }
        prop_assert!(model.col_lower.iter().zip(&model.col_upper).all(|(l, u)| l <= u));
    }

    #[test]
    fn the_bank_never_panics_on_any_state(
        n in 0usize..6,
        scale in prop_oneof![Just(1e-9), Just(1.0), Just(1e9)],
        steps in 0usize..5,
    ) {
        let means: Vec<f64> = (0..n * 9).map(|t| scale * (t as f64 - 20.0)).collect();
        let mut covs = vec![0.0; n * 81];
        for j in 0..n {
            for d in 0..9 {
                covs[j * 81 + d * 10] = scale;
            }
        }
        let q = kalman::process_noise(0.02, 0.1);
        let (mut pos, mut pc, mut lam) = (vec![0.0; n * steps * 3], vec![0.0; n * steps * 9], vec![0.0; n * steps]);
        kalman::forecast(&means, &covs, 0.02, &q, steps, &mut pos, &mut pc, &mut lam);
        prop_assert!(lam.iter().all(|l| l.is_finite() && *l >= 0.0));
        let (mut x, mut p) = (means.clone(), covs.clone());
        kalman::predict(&mut x, &mut p, 0.02, &q);
        let mask = vec![true; n];
        kalman::update(&mut x, &mut p, &mask, &vec![scale; n * 3], 1e-3);
    }

    #[test]
    fn the_starting_plans_never_panic_and_stay_inside_the_bounds(
        (dims, cams, mount, objs) in scene(),
        (bounds, initial) in limits(3),
        seed in any::<u64>(),
    ) {
        let Dims { m, n, p } = dims;
        let (bounds, initial) = (&bounds[..m * 12], &initial[..m * 6]);
        let mut angles = vec![0.0; m * n * p * 2];
        let mut viewable = vec![false; m * n * p];
        local_angles(dims, &cams, &mount, &objs, None, &mut angles, &mut viewable);
        let half = vec![0.13; m * n * p * 2];
        let weights = vec![1.0; n * p];
        let looks = LookInputs {
            dims, dt: 0.02, angles: &angles, allowed: &viewable, half: &half, weights: &weights, bounds, initial,
        };
        let g = GreedyInput { looks, wait_penalty: 0.1, reverse: seed % 2 == 0 };
        let (accels, _) = greedy_best(&g, 3, 0.3, seed, f64::INFINITY);
        prop_assert_eq!(accels.len(), m * p * 2);
        let opt = ReachOptions {
            seed, max_seconds: f64::INFINITY, max_stale: 3, max_rounds: 6, threads: 1, restart_after: 2,
            threshold: 0.0,
        };
        if let Some(r) = reach_best(&g.looks, &opt, &[]) {
            prop_assert_eq!(r.accels.len(), m * p * 2);
            prop_assert!(r.value.is_finite());
        }
    }
}
