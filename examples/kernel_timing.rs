//! Times the pure kernels without Python: `cargo run --release --example kernel_timing`.
//! Prints the median of 15 runs per kernel at (m, n, p) = (8, 500, 60).
use std::time::Instant;

use _core::geometry::{self, Dims};
use _core::{kalman, milp};

fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..15)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

fn main() {
    let dims = Dims {
        m: 8,
        n: 500,
        p: 60,
    };
    let Dims { m, n, p } = dims;
    let cams: Vec<f64> = (0..m * p * 3)
        .map(|t| if t % 3 == 1 { 100.0 } else { (t % 7) as f64 })
        .collect();
    let mount: Vec<f64> = (0..m)
        .flat_map(|_| [-std::f64::consts::FRAC_PI_2, 0.0])
        .collect();
    let objs: Vec<f64> = (0..n * p * 3)
        .map(|t| ((t * 37) % 101) as f64 - 50.0)
        .collect();
    let theta0 = vec![0.0; m];
    let mut out = vec![0.0; m * n * p * 2];
    let mut ok = vec![false; m * n * p];
    let t_ang = median_ms(|| {
        geometry::local_angles(dims, &cams, &mount, &objs, Some(&theta0), &mut out, &mut ok)
    });
    let t_alloc_ang = median_ms(|| {
        let mut out = vec![0.0; m * n * p * 2];
        let mut ok = vec![false; m * n * p];
        geometry::local_angles(dims, &cams, &mount, &objs, Some(&theta0), &mut out, &mut ok);
        std::hint::black_box((out, ok));
    });
    let weights = vec![1.0; n * p];
    let fov = vec![0.26; m * 2];
    let bounds: Vec<f64> = (0..m)
        .flat_map(|_| {
            [
                -15.7, 15.7, -15.7, 15.7, -10.0, 10.0, -10.0, 10.0, -100.0, 100.0, -100.0, 100.0,
            ]
        })
        .collect();
    let initial = vec![0.0; m * 6];
    let input = milp::MilpInput {
        dims,
        dt: 0.02,
        angles: &out,
        viewable: &ok,
        weights: &weights,
        fov: &fov,
        margin: 1e-6,
        look_margin: None,
        bounds: &bounds,
        initial: &initial,
        reach: None,
        terminal: &[],
    };
    let t_milp = median_ms(|| {
        std::hint::black_box(milp::build(&input));
    });
    let model = milp::build(&input);
    let t_copy = median_ms(|| {
        std::hint::black_box((
            model.a_index.clone(),
            model.a_value.clone(),
            model.row_upper.clone(),
            model.row_lower.clone(),
            model.col_lower.clone(),
            model.col_upper.clone(),
            model.col_cost.clone(),
            model.integrality.clone(),
            model.a_start.clone(),
        ));
    });
    let means: Vec<f64> = (0..n * 9).map(|t| t as f64 * 0.01).collect();
    let covs: Vec<f64> = (0..n)
        .flat_map(|_| (0..81).map(|t| if t % 10 == 0 { 1.0 } else { 0.0 }))
        .collect();
    let q = kalman::process_noise(0.02, 0.1);
    let (mut pos, mut pc, mut lam) = (vec![0.0; n * p * 3], vec![0.0; n * p * 9], vec![0.0; n * p]);
    let t_fc =
        median_ms(|| kalman::forecast(&means, &covs, 0.02, &q, p, &mut pos, &mut pc, &mut lam));
    println!("threads {}", rayon::current_num_threads());
    println!(
        "local angles+unwrap {t_ang:.3} ms ({:.1} ns/triple), with allocation {t_alloc_ang:.3} ms",
        t_ang * 1e6 / (m * n * p) as f64
    );
    println!(
        "milp build {t_milp:.3} ms, clone of outputs {t_copy:.3} ms, ratio {:.2}",
        t_milp / t_copy
    );
    println!("kalman forecast {t_fc:.3} ms");
}
