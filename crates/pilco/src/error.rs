//! The one error type of the crate: every fallible function returns [`PilcoError`].

use thiserror::Error;

/// What can go wrong in PILCO's maths. Dimension errors name both the expected and the found size
/// so a caller wiring the library into a task sees which array is wrong.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PilcoError {
    /// An array had the wrong size.
    #[error("dimension mismatch in {what}: expected {expected}, found {found}")]
    Dimension {
        /// Which argument or intermediate quantity was wrong.
        what: String,
        /// The size the caller had to supply.
        expected: usize,
        /// The size the caller supplied.
        found: usize,
    },
    /// A matrix that must be symmetric positive definite was not (Cholesky failed).
    #[error("{what} is not positive definite (Cholesky failed at pivot {pivot})")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
        /// Index of the first non-positive pivot.
        pivot: usize,
    },
    /// A square matrix was singular to working precision (LU found a zero pivot).
    #[error("{what} is singular")]
    Singular {
        /// Which matrix.
        what: String,
    },
    /// An input was NaN or infinite, or a value left its valid range.
    #[error("invalid value for {what}: {reason}")]
    InvalidValue {
        /// Which argument.
        what: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A data set had no rows (a GP needs at least one training point).
    #[error("{what} is empty")]
    Empty {
        /// Which data set.
        what: String,
    },
}

impl PilcoError {
    /// Shorthand for [`PilcoError::Dimension`].
    pub(crate) fn dim(what: impl Into<String>, expected: usize, found: usize) -> Self {
        Self::Dimension {
            what: what.into(),
            expected,
            found,
        }
    }

    /// Shorthand for [`PilcoError::InvalidValue`].
    pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidValue {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, PilcoError>;
