//! The crate's error type.

use core::fmt;

/// Why an encoder could not be built or a frame could not be encoded.
///
/// Encoders never panic on bad input: every length, size and value check ends in one of these
/// variants. When an encode call returns an error, the contents of its output buffer are
/// unspecified.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum EncodeError {
    /// A scan had a different number of rays than its [`ScanGeometry`](crate::ScanGeometry).
    ScanLength {
        /// Rays the geometry describes.
        expected: usize,
        /// Rays in the scan that was passed.
        actual: usize,
    },
    /// A finite range was negative; a sensor never measures that, so the scan is corrupt.
    NegativeRange {
        /// Index of the offending ray.
        index: usize,
        /// The range that was found, in metres.
        value: f32,
    },
    /// An image, map or geometry would have zero pixels or zero rays.
    ZeroSize {
        /// What was empty, e.g. `"polar bar chart height"`.
        what: &'static str,
    },
    /// A caller-provided buffer (input or output) had the wrong length.
    BufferLength {
        /// Which buffer, e.g. `"polar bar chart image"`.
        what: &'static str,
        /// Required number of elements.
        expected: usize,
        /// Number of elements passed.
        actual: usize,
    },
    /// A parameter outside its valid domain (non-finite, non-positive, too large, ...).
    InvalidParameter {
        /// Name of the parameter, e.g. `"max_distance"`.
        name: &'static str,
        /// What the parameter must satisfy.
        reason: &'static str,
    },
    /// One frame of a batch failed; `error` says why.
    InFrame {
        /// Index of the frame within the batch.
        frame: usize,
        /// The error of that frame.
        error: Box<EncodeError>,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ScanLength { expected, actual } => {
                write!(f, "scan has {actual} rays, the geometry expects {expected}")
            }
            Self::NegativeRange { index, value } => {
                write!(f, "ray {index} has a negative range ({value} m)")
            }
            Self::ZeroSize { what } => write!(f, "{what} is zero"),
            Self::BufferLength {
                what,
                expected,
                actual,
            } => write!(
                f,
                "{what} buffer has {actual} elements, {expected} are required"
            ),
            Self::InvalidParameter { name, reason } => {
                write!(f, "invalid parameter `{name}`: {reason}")
            }
            Self::InFrame { frame, error } => write!(f, "frame {frame}: {error}"),
        }
    }
}

impl core::error::Error for EncodeError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::InFrame { error, .. } => Some(error.as_ref()),
            _ => None,
        }
    }
}

/// Returns an [`EncodeError::BufferLength`] unless `actual == expected`.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    actual: usize,
) -> Result<(), EncodeError> {
    if expected == actual {
        Ok(())
    } else {
        Err(EncodeError::BufferLength {
            what,
            expected,
            actual,
        })
    }
}

/// Returns an [`EncodeError::InvalidParameter`] unless `value` is finite and positive.
pub(crate) fn check_positive(name: &'static str, value: f32) -> Result<(), EncodeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EncodeError::InvalidParameter {
            name,
            reason: "must be finite and positive",
        })
    }
}

/// Returns an [`EncodeError::ZeroSize`] if `value` is zero.
pub(crate) fn check_nonzero(what: &'static str, value: usize) -> Result<(), EncodeError> {
    if value == 0 {
        Err(EncodeError::ZeroSize { what })
    } else {
        Ok(())
    }
}
