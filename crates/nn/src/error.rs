//! The crate's error type.
//!
//! Policy: misuse that is a programming error (shape mismatch, wrong rank, index out of range) panics
//! with `#[track_caller]` and a message naming the op and the shapes, documented under `# Panics` on
//! each function. Conditions that depend on data or the outside world (a non-finite value found by the
//! debug check in backward, I/O, a malformed checkpoint) are returned as [`NnError`].

use std::path::PathBuf;

/// Errors returned by fallible operations of this crate.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// The debug check of [`crate::Tape::set_nan_check`] found a NaN or infinity in a gradient.
    #[error("non-finite gradient produced by the backward pass of op `{op}` for input {input} of shape {shape:?}")]
    NonFiniteGradient {
        /// Name of the op whose backward produced the value.
        op: &'static str,
        /// Index of the op input whose gradient is not finite.
        input: usize,
        /// Shape of that gradient.
        shape: Vec<usize>,
    },
    /// Reading or writing a file failed.
    #[error("i/o error on {path:?}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A checkpoint could not be encoded or decoded.
    #[error("checkpoint {path:?}: {message}")]
    Checkpoint {
        /// The file involved.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A loaded tensor does not have the shape of the parameter it should fill.
    #[error("checkpoint tensor `{name}` has shape {found:?}, expected {expected:?}")]
    ShapeMismatch {
        /// Tensor name.
        name: String,
        /// Shape in the parameter store.
        expected: Vec<usize>,
        /// Shape in the file.
        found: Vec<usize>,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = NnError> = std::result::Result<T, E>;
