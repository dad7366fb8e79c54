//! Errors of the bindings, and the Python exceptions they become.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;
use racing_sim::SimError;

/// What can go wrong between Python and the simulator.
#[derive(Debug, thiserror::Error)]
pub enum PyEnvError {
    /// The track could not be resolved or loaded (the message names the file).
    #[error("{0}")]
    Track(String),
    /// An argument of the environment (parameters, observation keys, mode, sizes) is invalid.
    #[error("{0}")]
    Argument(String),
    /// An action has the wrong shape or a value that is not a finite number.
    #[error("{0}")]
    Action(String),
    /// `step` on an environment whose episode is over (or never started).
    #[error("{0}")]
    NeedsReset(String),
    /// The simulator refused a call.
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl From<PyEnvError> for PyErr {
    fn from(e: PyEnvError) -> PyErr {
        let message = e.to_string();
        match e {
            PyEnvError::NeedsReset(_) | PyEnvError::Sim(SimError::NeedsReset) => {
                PyRuntimeError::new_err(message)
            }
            PyEnvError::Sim(SimError::Record { .. }) => PyRuntimeError::new_err(message),
            _ => PyValueError::new_err(message),
        }
    }
}
