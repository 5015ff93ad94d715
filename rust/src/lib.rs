//! camcoord_rs kernels: batched spherical transforms (docs/method.md §3), MILP assembly in CSC form
//! (docs/method.md §5) and a bank of constant-acceleration Kalman filters (docs/method.md §6).
//!
//! The kernel modules are plain Rust over flat slices and never touch Python; the PyO3
//! bindings live in `py` and are compiled only with the `python` feature (maturin sets it).

// The kernels walk several flat arrays with one index (camera, object, step, axis); an index
// loop says that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod alloc;
pub mod fastmath;
pub mod geometry;
pub mod greedy;
pub mod kalman;
pub mod milp;
pub mod reach;
pub mod tour;

#[cfg(test)]
mod fuzz;

#[cfg(feature = "python")]
mod py;
