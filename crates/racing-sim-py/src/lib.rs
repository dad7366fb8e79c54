//! The simulator as a Python package: the native module `lidar_racing._native` under the
//! Gymnasium environments of `python/lidar_racing/` (see `docs/python.md`).
//!
//! The Rust side holds everything that runs per step: [`batch`] steps one or many
//! `racing_sim::RacingEnv`s (on threads, with Gymnasium's autoreset modes) and writes the
//! [`observation`]s straight into fresh numpy arrays; [`py_sim`] is the thin pyo3 layer;
//! [`policy`] runs trained agents on scans from Python.

pub mod batch;
pub mod config;
mod convert;
mod error;
pub mod observation;
pub mod policy;
pub mod py_sim;
pub mod render;
pub mod track_source;

pub use error::PyEnvError;

use pyo3::prelude::*;

/// The native module: `Track` (a loaded track), `Sim` (one or many environments on it) and
/// `Policy` (a trained agent).
#[pymodule]
mod _native {
    #[pymodule_export]
    use super::policy::PyPolicy;
    #[pymodule_export]
    use super::py_sim::{PySim, PyTrack};
}
