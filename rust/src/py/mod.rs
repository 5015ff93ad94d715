//! PyO3 bindings: argument checks, GIL release around the kernels, zero-copy outputs.
//!
//! Every binding checks shapes (so no kernel can index out of range) and the scalars it
//! needs; a bad argument is a `ValueError` naming it. Semantic checks that need more context
//! (bounds ordering, initial state inside its bounds, ...) live once, in the Python layer
//! (`camcoord_rs/_validate.py`). Outputs are moved into NumPy arrays without copying.

use std::borrow::Cow;

use numpy::ndarray::{Array, Dimension, IntoDimension};
use numpy::{
    IntoPyArray, PyArray, PyReadonlyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyReadonlyArray4, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::alloc::{try_zeroed, zeroed};
use crate::geometry::{self, Dims};
use crate::{greedy, kalman, milp, reach, tour};

/// A NumPy array handed back to Python.
type PyArr<'py, T, D> = Bound<'py, PyArray<T, D>>;

/// The array's elements in C order, borrowed when already C-contiguous. (`as_slice` alone
/// also accepts Fortran-ordered arrays, whose memory is not in C order: a transposed array or
/// a column slice such as `states[:, :3][:, None]` would be read scrambled.)
fn contiguous<'a, T: numpy::Element + Copy, D: Dimension>(
    a: &'a PyReadonlyArray<'_, T, D>,
) -> Cow<'a, [T]> {
    if a.is_c_contiguous() {
        if let Ok(s) = a.as_slice() {
            return Cow::Borrowed(s);
        }
    }
    Cow::Owned(a.as_array().iter().copied().collect())
}

/// Checks what every planning kernel takes besides its own arrays: weights (n, p), camera
/// bounds (m, 3, 2, 2), current camera states (m, 3, 2) and the step length.
fn check_plan_inputs(
    dims: Dims,
    weights: &[usize],
    bounds: &[usize],
    initial: &[usize],
    dt: f64,
) -> PyResult<()> {
    let Dims { m, n, p } = dims;
    check_shape("weights", weights, &[Some(n), Some(p)])?;
    check_shape("bounds", bounds, &[Some(m), Some(3), Some(2), Some(2)])?;
    check_shape("initial", initial, &[Some(m), Some(3), Some(2)])?;
    check_positive("dt", dt)
}

/// Checks `a.shape()` against `want`, where `None` accepts any extent.
fn check_shape(name: &str, got: &[usize], want: &[Option<usize>]) -> PyResult<()> {
    let ok =
        got.len() == want.len() && got.iter().zip(want).all(|(g, w)| w.is_none_or(|w| *g == w));
    if ok {
        return Ok(());
    }
    let want: Vec<String> = want
        .iter()
        .map(|w| w.map_or("*".to_string(), |w| w.to_string()))
        .collect();
    Err(PyValueError::new_err(format!(
        "{name}: expected shape ({}), got {:?}",
        want.join(", "),
        got
    )))
}

fn check_positive(name: &str, v: f64) -> PyResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name}: must be a finite number > 0, got {v}"
        )))
    }
}

fn to_numpy<'py, T: numpy::Element, Sh: IntoDimension>(
    py: Python<'py>,
    shape: Sh,
    data: Vec<T>,
) -> PyResult<PyArr<'py, T, Sh::Dim>> {
    let arr = Array::from_shape_vec(shape, data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(arr.into_pyarray(py))
}

/// Sizes (m, n, p) from camera positions (m, p, 3) and objects (n, p, 3).
fn dims_of(
    cameras: &PyReadonlyArray3<f64>,
    objects: &PyReadonlyArray3<f64>,
    mount_rows: usize,
) -> PyResult<Dims> {
    let cs = cameras.shape();
    check_shape("camera_positions", cs, &[None, None, Some(3)])?;
    let (m, p) = (cs[0], cs[1]);
    check_shape("objects", objects.shape(), &[None, Some(p), Some(3)])?;
    if mount_rows != m {
        return Err(PyValueError::new_err(format!(
            "mount: expected {m} rows (one per camera), got {mount_rows}"
        )));
    }
    Ok(Dims {
        m,
        n: objects.shape()[0],
        p,
    })
}

/// Local angles (m, n, p, 2) of objects (n, p, 3) seen from cameras (m, p, 3) with mount
/// (m, 2), unwrapped against `theta0` (m,) when given; also the (m, n, p) viewable mask.
#[pyfunction]
#[pyo3(signature = (camera_positions, mount, objects, theta0=None))]
fn local_angles<'py>(
    py: Python<'py>,
    camera_positions: PyReadonlyArray3<'py, f64>,
    mount: PyReadonlyArray2<'py, f64>,
    objects: PyReadonlyArray3<'py, f64>,
    theta0: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<(PyArr<'py, f64, numpy::Ix4>, PyArr<'py, bool, numpy::Ix3>)> {
    check_shape("mount", mount.shape(), &[None, Some(2)])?;
    let dims = dims_of(&camera_positions, &objects, mount.shape()[0])?;
    if let Some(t0) = &theta0 {
        check_shape("theta0", t0.shape(), &[Some(dims.m)])?;
    }
    let (cams, mnt, objs) = (
        contiguous(&camera_positions),
        contiguous(&mount),
        contiguous(&objects),
    );
    let t0 = theta0.as_ref().map(contiguous);
    let Dims { m, n, p } = dims;
    let (angles, viewable) = py.detach(|| {
        let mut out = zeroed::<f64>(m * n * p * 2);
        let mut viewable = zeroed::<bool>(m * n * p);
        geometry::local_angles(
            dims,
            &cams,
            &mnt,
            &objs,
            t0.as_deref(),
            &mut out,
            &mut viewable,
        );
        (out, viewable)
    });
    Ok((
        to_numpy(py, (m, n, p, 2), angles)?,
        to_numpy(py, (m, n, p), viewable)?,
    ))
}

/// Azimuth unwrapping of docs/method.md §3 on a copy of `angles` (m, n, p, 2); `theta0` (m,).
#[pyfunction]
fn unwrap_azimuth<'py>(
    py: Python<'py>,
    angles: PyReadonlyArray4<'py, f64>,
    theta0: PyReadonlyArray1<'py, f64>,
) -> PyResult<PyArr<'py, f64, numpy::Ix4>> {
    let s = angles.shape().to_vec();
    check_shape("angles", &s, &[None, None, None, Some(2)])?;
    check_shape("theta0", theta0.shape(), &[Some(s[0])])?;
    let dims = Dims {
        m: s[0],
        n: s[1],
        p: s[2],
    };
    let mut out = contiguous(&angles).into_owned();
    let t0 = contiguous(&theta0);
    py.detach(|| geometry::unwrap_azimuth(dims, &mut out, &t0));
    to_numpy(py, (s[0], s[1], s[2], 2), out)
}

/// Assembles the MILP of one planning cycle (local angles, unwrapping and CSC assembly fused); with
/// `tighten`, angle bounds and big-M from the reachable angles (same optimum, tighter model).
///
/// Returns a dict with the HiGHS arrays, `num_col` and `num_row`.
#[pyfunction]
#[pyo3(signature = (camera_positions, mount, fov, bounds, initial, objects, weights, dt, fov_margin, tighten=false, look_margin=None, terminal=None))]
#[allow(clippy::too_many_arguments)]
fn build_milp<'py>(
    py: Python<'py>,
    camera_positions: PyReadonlyArray3<'py, f64>,
    mount: PyReadonlyArray2<'py, f64>,
    fov: PyReadonlyArray2<'py, f64>,
    bounds: PyReadonlyArray4<'py, f64>,
    initial: PyReadonlyArray3<'py, f64>,
    objects: PyReadonlyArray3<'py, f64>,
    weights: PyReadonlyArray2<'py, f64>,
    dt: f64,
    fov_margin: f64,
    tighten: bool,
    look_margin: Option<PyReadonlyArray4<'py, f64>>,
    terminal: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    check_shape("mount", mount.shape(), &[None, Some(2)])?;
    let dims = dims_of(&camera_positions, &objects, mount.shape()[0])?;
    let Dims { m, n, p } = dims;
    if p < 1 {
        return Err(PyValueError::new_err(
            "objects: need at least one planning step (p >= 1)",
        ));
    }
    check_shape("fov", fov.shape(), &[Some(m), Some(2)])?;
    check_plan_inputs(dims, weights.shape(), bounds.shape(), initial.shape(), dt)?;
    // the model's int32 CSC indices must number its entries and rows (in u128: no overflow here)
    let (mu, nu, pu) = (m as u128, n as u128, p as u128);
    let extra = terminal.as_ref().map_or(0, |t| t.shape()[0] as u128);
    let largest = (9 * mu * nu * pu + 14 * mu * pu + 2 * nu * pu + 2 * extra)
        .max(4 * mu * nu * pu + nu * pu + nu + 4 * mu * pu + extra);
    if largest > i32::MAX as u128 {
        return Err(PyValueError::new_err(format!(
            "objects: a model of {m} cameras × {n} objects × {p} steps needs {largest} entries, more than the \
             {} its int32 indices can number", i32::MAX
        )));
    }
    let (cams, mnt, objs) = (
        contiguous(&camera_positions),
        contiguous(&mount),
        contiguous(&objects),
    );
    let min_half_fov = fov
        .as_array()
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(0.5 * b));
    if !(fov_margin >= 0.0 && fov_margin < min_half_fov) {
        return Err(PyValueError::new_err(format!(
            "fov_margin: must lie in [0, half the smallest field of view = {min_half_fov}), got {fov_margin}"
        )));
    }
    let (fov_s, bnd, ini, w) = (
        contiguous(&fov),
        contiguous(&bounds),
        contiguous(&initial),
        contiguous(&weights),
    );
    if let Some(lm) = &look_margin {
        check_shape(
            "look_margin",
            lm.shape(),
            &[Some(m), Some(n), Some(p), Some(2)],
        )?;
    }
    let lm = look_margin.as_ref().map(contiguous);
    let term: Vec<f64> = match &terminal {
        None => Vec::new(),
        Some(t) => {
            check_shape("terminal", t.shape(), &[None, Some(5)])?;
            let t = contiguous(t).to_vec();
            for row in t.chunks_exact(5) {
                let (camera, axis) = (row[0], row[1]);
                if !row.iter().all(|v| v.is_finite())
                    || camera.fract() != 0.0
                    || !(0.0..m as f64).contains(&camera)
                    || !(axis == 0.0 || axis == 1.0)
                {
                    return Err(PyValueError::new_err(format!(
                        "terminal: every row must be (camera in 0..{m}, axis 0 or 1, finite cx, cv, bound), got {row:?}"
                    )));
                }
            }
            t
        }
    };
    if let Some(lm) = &lm {
        if let Some(bad) = lm.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(PyValueError::new_err(format!(
                "look_margin: must be finite and >= 0, got {bad}"
            )));
        }
    }

    let (model, angles, viewable) = py.detach(|| {
        let mut angles = zeroed::<f64>(m * n * p * 2);
        let mut viewable = zeroed::<bool>(m * n * p);
        let theta0: Vec<f64> = (0..m).map(|i| ini[(i * 3 + milp::ANGLE) * 2 + 1]).collect();
        geometry::local_angles(
            dims,
            &cams,
            &mnt,
            &objs,
            Some(&theta0),
            &mut angles,
            &mut viewable,
        );
        let reach = tighten.then(|| milp::reachable_angles(dims, dt, &bnd, &ini));
        let model = milp::build(&milp::MilpInput {
            dims,
            dt,
            angles: &angles,
            viewable: &viewable,
            weights: &w,
            fov: &fov_s,
            margin: fov_margin,
            look_margin: lm.as_deref(),
            bounds: &bnd,
            initial: &ini,
            reach: reach.as_deref(),
            terminal: &term,
        });
        (model, angles, viewable)
    });

    let d = PyDict::new(py);
    // the unwrapped angles the model was built from, e.g. to turn a trajectory into a start
    d.set_item("angles", to_numpy(py, (m, n, p, 2), angles)?)?;
    d.set_item("viewable", to_numpy(py, (m, n, p), viewable)?)?;
    d.set_item("num_col", model.num_col)?;
    d.set_item("num_row", model.num_row)?;
    d.set_item("col_cost", model.col_cost.into_pyarray(py))?;
    d.set_item("col_lower", model.col_lower.into_pyarray(py))?;
    d.set_item("col_upper", model.col_upper.into_pyarray(py))?;
    d.set_item("integrality", model.integrality.into_pyarray(py))?;
    d.set_item("row_lower", model.row_lower.into_pyarray(py))?;
    d.set_item("row_upper", model.row_upper.into_pyarray(py))?;
    d.set_item("a_start", model.a_start.into_pyarray(py))?;
    d.set_item("a_index", model.a_index.into_pyarray(py))?;
    d.set_item("a_value", model.a_value.into_pyarray(py))?;
    Ok(d)
}

/// Checks `means` (n, 9) and `covs` (n, 9, 9) and returns n.
fn bank_size(means: &PyReadonlyArray2<f64>, covs: &PyReadonlyArray3<f64>) -> PyResult<usize> {
    check_shape("means", means.shape(), &[None, Some(9)])?;
    let n = means.shape()[0];
    check_shape("covs", covs.shape(), &[Some(n), Some(9), Some(9)])?;
    Ok(n)
}

/// One predict step of the bank; returns new (means, covs).
#[pyfunction]
fn kalman_predict<'py>(
    py: Python<'py>,
    means: PyReadonlyArray2<'py, f64>,
    covs: PyReadonlyArray3<'py, f64>,
    dt: f64,
    accel_noise_var: f64,
) -> PyResult<BankArrays<'py>> {
    let n = bank_size(&means, &covs)?;
    check_positive("dt", dt)?;
    check_positive("accel_noise_var", accel_noise_var)?;
    let (mut x, mut p) = (
        contiguous(&means).into_owned(),
        contiguous(&covs).into_owned(),
    );
    py.detach(|| {
        kalman::predict(
            &mut x,
            &mut p,
            dt,
            &kalman::process_noise(dt, accel_noise_var),
        )
    });
    bank_arrays(py, n, x, p)
}

type BankArrays<'py> = (PyArr<'py, f64, numpy::Ix2>, PyArr<'py, f64, numpy::Ix3>);

/// A bank's new (means (n, 9), covs (n, 9, 9)) handed to NumPy.
fn bank_arrays<'py>(
    py: Python<'py>,
    n: usize,
    x: Vec<f64>,
    p: Vec<f64>,
) -> PyResult<BankArrays<'py>> {
    Ok((to_numpy(py, (n, 9), x)?, to_numpy(py, (n, 9, 9), p)?))
}

/// Position update of the filters selected by `mask` (n,) with measurements `z` (n, 3).
#[pyfunction]
fn kalman_update<'py>(
    py: Python<'py>,
    means: PyReadonlyArray2<'py, f64>,
    covs: PyReadonlyArray3<'py, f64>,
    mask: PyReadonlyArray1<'py, bool>,
    z: PyReadonlyArray2<'py, f64>,
    meas_var: f64,
) -> PyResult<BankArrays<'py>> {
    let n = bank_size(&means, &covs)?;
    check_shape("mask", mask.shape(), &[Some(n)])?;
    check_shape("z", z.shape(), &[Some(n), Some(3)])?;
    check_positive("meas_var", meas_var)?;
    let (mut x, mut p) = (
        contiguous(&means).into_owned(),
        contiguous(&covs).into_owned(),
    );
    let (mk, zs) = (contiguous(&mask), contiguous(&z));
    let ok = py.detach(|| kalman::update(&mut x, &mut p, &mk, &zs, meas_var));
    if !ok {
        return Err(PyValueError::new_err(
            "covs: innovation covariance is singular for a masked filter",
        ));
    }
    bank_arrays(py, n, x, p)
}

/// Positions (n, steps, 3), position covariances (n, steps, 3, 3), their largest eigenvalues
/// (n, steps).
type Forecast<'py> = (
    PyArr<'py, f64, numpy::Ix3>,
    PyArr<'py, f64, numpy::Ix4>,
    PyArr<'py, f64, numpy::Ix2>,
);

/// Forecast over `steps` steps: positions (n, steps, 3), position covariances
/// (n, steps, 3, 3) and their largest eigenvalues (n, steps).
#[pyfunction]
fn kalman_forecast<'py>(
    py: Python<'py>,
    means: PyReadonlyArray2<'py, f64>,
    covs: PyReadonlyArray3<'py, f64>,
    dt: f64,
    accel_noise_var: f64,
    steps: usize,
) -> PyResult<Forecast<'py>> {
    let n = bank_size(&means, &covs)?;
    check_positive("dt", dt)?;
    check_positive("accel_noise_var", accel_noise_var)?;
    let (x, p) = (contiguous(&means), contiguous(&covs));
    let cells = n.checked_mul(steps);
    let memory = |e: String| {
        PyMemoryError::new_err(format!(
            "steps: a forecast of {n} filters × {steps} steps: {e}"
        ))
    };
    let mut pos = try_zeroed::<f64>(cells.and_then(|c| c.checked_mul(3))).map_err(memory)?;
    let mut pc = try_zeroed::<f64>(cells.and_then(|c| c.checked_mul(9))).map_err(memory)?;
    let mut lam = try_zeroed::<f64>(cells).map_err(memory)?;
    let (pos, pc, lam) = py.detach(|| {
        kalman::forecast(
            &x,
            &p,
            dt,
            &kalman::process_noise(dt, accel_noise_var),
            steps,
            &mut pos,
            &mut pc,
            &mut lam,
        );
        (pos, pc, lam)
    });
    Ok((
        to_numpy(py, (n, steps, 3), pos)?,
        to_numpy(py, (n, steps, 3, 3), pc)?,
        to_numpy(py, (n, steps), lam)?,
    ))
}

/// Largest eigenvalue of each symmetric 3×3 matrix in `mats` (N, 3, 3).
#[pyfunction]
fn lambda_max<'py>(
    py: Python<'py>,
    mats: PyReadonlyArray3<'py, f64>,
) -> PyResult<PyArr<'py, f64, numpy::Ix1>> {
    check_shape("mats", mats.shape(), &[None, Some(3), Some(3)])?;
    let n = mats.shape()[0];
    let a = contiguous(&mats);
    let out = py.detach(|| {
        let mut out = vec![0.0; n];
        kalman::lambda_max_batch(&a, &mut out);
        out
    });
    to_numpy(py, n, out)
}

/// Outer bounds (m, 2, p, 2) of the angles each camera can reach at each step.
#[pyfunction]
fn reachable_angles<'py>(
    py: Python<'py>,
    bounds: PyReadonlyArray4<'py, f64>,
    initial: PyReadonlyArray3<'py, f64>,
    dt: f64,
    steps: usize,
) -> PyResult<PyArr<'py, f64, numpy::Ix4>> {
    check_shape("bounds", bounds.shape(), &[None, Some(3), Some(2), Some(2)])?;
    let m = bounds.shape()[0];
    check_shape("initial", initial.shape(), &[Some(m), Some(3), Some(2)])?;
    check_positive("dt", dt)?;
    let dims = Dims { m, n: 0, p: steps };
    let out = milp::reachable_angles(dims, dt, &contiguous(&bounds), &contiguous(&initial));
    to_numpy(py, (m, 2, steps, 2), out)
}

/// The arrays every look-planning kernel takes (`greedy::LookInputs`), shape-checked and made
/// contiguous.
struct LookArrays<'a> {
    dims: Dims,
    angles: Cow<'a, [f64]>,
    allowed: Cow<'a, [bool]>,
    half: Cow<'a, [f64]>,
    weights: Cow<'a, [f64]>,
    bounds: Cow<'a, [f64]>,
    initial: Cow<'a, [f64]>,
}

impl<'a> LookArrays<'a> {
    fn check(
        angles: &'a PyReadonlyArray4<'_, f64>,
        allowed: &'a PyReadonlyArray3<'_, bool>,
        half: &'a PyReadonlyArray4<'_, f64>,
        weights: &'a PyReadonlyArray2<'_, f64>,
        bounds: &'a PyReadonlyArray4<'_, f64>,
        initial: &'a PyReadonlyArray3<'_, f64>,
        dt: f64,
    ) -> PyResult<Self> {
        let s = angles.shape().to_vec();
        check_shape("angles", &s, &[None, None, None, Some(2)])?;
        let dims = Dims {
            m: s[0],
            n: s[1],
            p: s[2],
        };
        let Dims { m, n, p } = dims;
        check_shape("allowed", allowed.shape(), &[Some(m), Some(n), Some(p)])?;
        check_shape("half", half.shape(), &[Some(m), Some(n), Some(p), Some(2)])?;
        check_plan_inputs(dims, weights.shape(), bounds.shape(), initial.shape(), dt)?;
        if p == 0 {
            return Err(PyValueError::new_err("angles: need at least one step"));
        }
        let bounds = contiguous(bounds);
        // the kernels clamp into these ranges (and `f64::clamp` panics on an inverted one)
        if bounds
            .chunks_exact(2)
            .any(|lh| lh[0].is_nan() || lh[1].is_nan() || lh[0] > lh[1])
        {
            return Err(PyValueError::new_err(
                "bounds: every (lower, upper) pair must be ordered and not NaN",
            ));
        }
        Ok(LookArrays {
            dims,
            angles: contiguous(angles),
            allowed: contiguous(allowed),
            half: contiguous(half),
            weights: contiguous(weights),
            bounds,
            initial: contiguous(initial),
        })
    }

    fn inputs(&self, dt: f64) -> greedy::LookInputs<'_> {
        greedy::LookInputs {
            dims: self.dims,
            dt,
            angles: &self.angles,
            allowed: &self.allowed,
            half: &self.half,
            weights: &self.weights,
            bounds: &self.bounds,
            initial: &self.initial,
        }
    }
}

/// Accelerations (m, p, 2) of the greedy plan (see `greedy.rs`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn greedy_plan<'py>(
    py: Python<'py>,
    angles: PyReadonlyArray4<'py, f64>,
    allowed: PyReadonlyArray3<'py, bool>,
    half: PyReadonlyArray4<'py, f64>,
    weights: PyReadonlyArray2<'py, f64>,
    bounds: PyReadonlyArray4<'py, f64>,
    initial: PyReadonlyArray3<'py, f64>,
    dt: f64,
    wait_penalty: f64,
    reverse: bool,
    restarts: usize,
    alpha: f64,
    seed: u64,
    max_seconds: f64,
) -> PyResult<PyArr<'py, f64, numpy::Ix3>> {
    let arrays = LookArrays::check(&angles, &allowed, &half, &weights, &bounds, &initial, dt)?;
    let Dims { m, p, .. } = arrays.dims;
    if !(0.0..=1.0).contains(&alpha) {
        return Err(PyValueError::new_err(format!(
            "alpha: must lie in [0, 1], got {alpha}"
        )));
    }
    if max_seconds.is_nan() || max_seconds < 0.0 {
        return Err(PyValueError::new_err(format!(
            "max_seconds: must be >= 0 (inf for no limit), got {max_seconds}"
        )));
    }
    let out = py.detach(|| {
        let g = greedy::GreedyInput {
            looks: arrays.inputs(dt),
            wait_penalty,
            reverse,
        };
        greedy::greedy_best(&g, restarts, alpha, seed, max_seconds).0
    });
    to_numpy(py, (m, p, 2), out)
}

/// The accelerations (m, p, 2), their plan's value and the rounds the search ran.
type ReachResult<'py> = (PyArr<'py, f64, numpy::Ix3>, f64, usize);

/// A look search's checked inputs: its arrays, its options and the looks it starts from.
struct ReachRequest<'a> {
    arrays: LookArrays<'a>,
    dt: f64,
    options: reach::ReachOptions,
    start: Vec<reach::Look>,
}

impl ReachRequest<'_> {
    fn problem(&self) -> reach::ReachProblem<'_> {
        reach::ReachProblem {
            inputs: self.arrays.inputs(self.dt),
            options: self.options,
            start: self.start.clone(),
        }
    }
}

/// `reach_plan`'s arguments, checked: shapes, finite values, the options' ranges.
#[allow(clippy::too_many_arguments)]
fn reach_request<'a>(
    angles: &'a PyReadonlyArray4<'_, f64>,
    allowed: &'a PyReadonlyArray3<'_, bool>,
    half: &'a PyReadonlyArray4<'_, f64>,
    weights: &'a PyReadonlyArray2<'_, f64>,
    bounds: &'a PyReadonlyArray4<'_, f64>,
    initial: &'a PyReadonlyArray3<'_, f64>,
    start: Option<&PyReadonlyArray3<'_, bool>>,
    (dt, seed, max_seconds, max_stale, max_rounds, restart_after, threads, threshold): ReachScalars,
) -> PyResult<ReachRequest<'a>> {
    let arrays = LookArrays::check(angles, allowed, half, weights, bounds, initial, dt)?;
    let Dims { m, n, p } = arrays.dims;
    let mut start_looks: Vec<reach::Look> = Vec::new();
    if let Some(start) = start {
        check_shape("start", start.shape(), &[Some(m), Some(n), Some(p)])?;
        let s = start.as_array();
        for i in 0..m {
            for k in 0..p {
                start_looks.extend((0..n).filter(|&j| s[[i, j, k]]).map(|j| (i, j, k)));
            }
        }
    }
    if max_seconds.is_nan() || max_seconds < 0.0 {
        return Err(PyValueError::new_err(format!(
            "max_seconds: must be >= 0 (inf for no limit), got {max_seconds}"
        )));
    }
    if !(0.0..1.0).contains(&threshold) {
        return Err(PyValueError::new_err(format!(
            "threshold: must lie in [0, 1), got {threshold}"
        )));
    }
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |t| t.get())
    } else {
        threads
    };
    if arrays
        .angles
        .iter()
        .chain(arrays.half.iter())
        .chain(arrays.weights.iter())
        .any(|x| !x.is_finite())
    {
        return Err(PyValueError::new_err(
            "angles, half, weights: must be finite",
        ));
    }
    let options = reach::ReachOptions {
        seed,
        max_seconds,
        max_stale,
        max_rounds,
        restart_after,
        threads,
        threshold,
    };
    Ok(ReachRequest {
        arrays,
        dt,
        options,
        start: start_looks,
    })
}

/// `reach_plan`'s scalar arguments: dt, seed, max_seconds, max_stale, max_rounds,
/// restart_after, threads, threshold.
type ReachScalars = (f64, u64, f64, usize, usize, usize, usize, f64);

fn reach_result<'py>(
    py: Python<'py>,
    dims: Dims,
    out: Option<reach::ReachResult>,
) -> PyResult<Option<ReachResult<'py>>> {
    match out {
        None => Ok(None),
        Some(r) => Ok(Some((
            to_numpy(py, (dims.m, dims.p, 2), r.accels)?,
            r.value,
            r.rounds,
        ))),
    }
}

/// (accelerations (m, p, 2), value of its looks, rounds) of the best look set the reachable-set
/// search finds (see `reach.rs`), or None when no trajectory stays inside the bounds. `start`
/// (m, n, p) bool: looks the first search begins from (camera by camera, step by step).
#[pyfunction]
#[pyo3(signature = (angles, allowed, half, weights, bounds, initial, dt, seed, max_seconds, max_stale,
    max_rounds, restart_after, threads, threshold, start=None))]
#[allow(clippy::too_many_arguments)]
fn reach_plan<'py>(
    py: Python<'py>,
    angles: PyReadonlyArray4<'py, f64>,
    allowed: PyReadonlyArray3<'py, bool>,
    half: PyReadonlyArray4<'py, f64>,
    weights: PyReadonlyArray2<'py, f64>,
    bounds: PyReadonlyArray4<'py, f64>,
    initial: PyReadonlyArray3<'py, f64>,
    dt: f64,
    seed: u64,
    max_seconds: f64,
    max_stale: usize,
    max_rounds: usize,
    restart_after: usize,
    threads: usize,
    threshold: f64,
    start: Option<PyReadonlyArray3<'py, bool>>,
) -> PyResult<Option<ReachResult<'py>>> {
    let scalars = (
        dt,
        seed,
        max_seconds,
        max_stale,
        max_rounds,
        restart_after,
        threads,
        threshold,
    );
    let req = reach_request(
        &angles,
        &allowed,
        &half,
        &weights,
        &bounds,
        &initial,
        start.as_ref(),
        scalars,
    )?;
    let out = py.detach(|| {
        let pr = req.problem();
        reach::reach_best(&pr.inputs, &pr.options, &pr.start)
    });
    reach_result(py, req.arrays.dims, out)
}

/// One problem of `reach_plan_batch`: `reach_plan`'s arrays (angles, allowed, half, weights,
/// bounds, initial, start or None) and its scalars.
type ReachBatchItem<'py> = (
    (
        PyReadonlyArray4<'py, f64>,
        PyReadonlyArray3<'py, bool>,
        PyReadonlyArray4<'py, f64>,
        PyReadonlyArray2<'py, f64>,
        PyReadonlyArray4<'py, f64>,
        PyReadonlyArray3<'py, f64>,
        Option<PyReadonlyArray3<'py, bool>>,
    ),
    ReachScalars,
);

/// What `reach_plan` returns, for every problem of `problems` (a list of `reach_plan`'s arrays
/// and scalars, see `ReachBatchItem`), the searches of all of them run on `workers` threads with
/// the GIL released once (`reach.rs`, `reach_best_batch`); `deadline` seconds from the call (inf
/// for none) caps every search.
#[pyfunction]
#[pyo3(signature = (problems, workers, deadline))]
fn reach_plan_batch<'py>(
    py: Python<'py>,
    problems: Vec<ReachBatchItem<'py>>,
    workers: usize,
    deadline: f64,
) -> PyResult<Vec<Option<ReachResult<'py>>>> {
    if workers == 0 {
        return Err(PyValueError::new_err("workers: must be >= 1, got 0"));
    }
    if deadline.is_nan() || deadline < 0.0 {
        return Err(PyValueError::new_err(format!(
            "deadline: must be >= 0 (inf for none), got {deadline}"
        )));
    }
    let requests = problems
        .iter()
        .enumerate()
        .map(|(b, ((an, al, h, w, bo, ini, st), scalars))| {
            reach_request(an, al, h, w, bo, ini, st.as_ref(), *scalars)
                .map_err(|e| PyValueError::new_err(format!("problems[{b}]: {}", e.value(py))))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let out = py.detach(|| {
        let batch: Vec<reach::ReachProblem> = requests.iter().map(|r| r.problem()).collect();
        reach::reach_best_batch(&batch, workers, deadline)
    });
    requests
        .iter()
        .zip(out)
        .map(|(r, o)| reach_result(py, r.arrays.dims, o))
        .collect()
}

/// (n,) the step at which a tour of the cameras over the next T steps reaches each object, −1
/// where it does not (see `tour.rs`). `angles` (m, n, T, 2); `due`, `todo` (n,); camera angles,
/// rates, rate and acceleration limits and tolerances (m, 2) each.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn tour_arrivals<'py>(
    py: Python<'py>,
    angles: PyReadonlyArray4<'py, f64>,
    due: PyReadonlyArray1<'py, i64>,
    todo: PyReadonlyArray1<'py, bool>,
    start_angles: PyReadonlyArray2<'py, f64>,
    start_rates: PyReadonlyArray2<'py, f64>,
    rate: PyReadonlyArray2<'py, f64>,
    acc: PyReadonlyArray2<'py, f64>,
    tol: PyReadonlyArray2<'py, f64>,
    dt: f64,
    sweeps: usize,
) -> PyResult<PyArr<'py, i64, numpy::Ix1>> {
    let s = angles.shape().to_vec();
    check_shape("angles", &s, &[None, None, None, Some(2)])?;
    let (m, n, steps) = (s[0], s[1], s[2]);
    if steps == 0 {
        return Err(PyValueError::new_err("angles: need at least one step"));
    }
    check_shape("due", due.shape(), &[Some(n)])?;
    check_shape("todo", todo.shape(), &[Some(n)])?;
    for (name, a) in [
        ("start_angles", &start_angles),
        ("start_rates", &start_rates),
        ("rate", &rate),
        ("acc", &acc),
        ("tol", &tol),
    ] {
        check_shape(name, a.shape(), &[Some(m), Some(2)])?;
    }
    check_positive("dt", dt)?;
    let limit = |name: &str, a: &[f64], positive: bool| -> PyResult<()> {
        match a
            .iter()
            .find(|v| !(v.is_finite() && (**v > 0.0 || (!positive && **v == 0.0))))
        {
            None => Ok(()),
            Some(v) => Err(PyValueError::new_err(format!(
                "{name}: every entry must be finite and {}, got {v}",
                if positive { "> 0" } else { ">= 0" }
            ))),
        }
    };
    let (rate, acc, tol) = (contiguous(&rate), contiguous(&acc), contiguous(&tol));
    limit("rate", &rate, true)?;
    limit("acc", &acc, true)?;
    limit("tol", &tol, false)?;
    let cameras: Vec<tour::TourCamera> = (0..m)
        .map(|i| tour::TourCamera {
            rate: [rate[2 * i], rate[2 * i + 1]],
            acc: [acc[2 * i], acc[2 * i + 1]],
            tol: [tol[2 * i], tol[2 * i + 1]],
        })
        .collect();
    let (angles, due, todo) = (contiguous(&angles), contiguous(&due), contiguous(&todo));
    let (start_angles, start_rates) = (contiguous(&start_angles), contiguous(&start_rates));
    let out = py.detach(|| {
        tour::tour_arrivals(&tour::TourInput {
            dims: Dims { m, n, p: steps },
            angles: &angles,
            due: &due,
            todo: &todo,
            start_angles: &start_angles,
            start_rates: &start_rates,
            cameras: &cameras,
            dt,
            sweeps,
        })
    });
    to_numpy(py, n, out)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(local_angles, m)?)?;
    m.add_function(wrap_pyfunction!(unwrap_azimuth, m)?)?;
    m.add_function(wrap_pyfunction!(build_milp, m)?)?;
    m.add_function(wrap_pyfunction!(kalman_predict, m)?)?;
    m.add_function(wrap_pyfunction!(kalman_update, m)?)?;
    m.add_function(wrap_pyfunction!(kalman_forecast, m)?)?;
    m.add_function(wrap_pyfunction!(lambda_max, m)?)?;
    m.add_function(wrap_pyfunction!(reachable_angles, m)?)?;
    m.add_function(wrap_pyfunction!(greedy_plan, m)?)?;
    m.add_function(wrap_pyfunction!(reach_plan, m)?)?;
    m.add_function(wrap_pyfunction!(reach_plan_batch, m)?)?;
    m.add_function(wrap_pyfunction!(tour_arrivals, m)?)?;
    Ok(())
}
