//! The ego-centric image frame of the occupancy crop and the LiDAR point image.
//!
//! A square image of `size` pixels a side covering `extent` metres: the car sits at the
//! image centre with its heading pointing up, so row 0 (top) is ahead of the car and column 0
//! is its left side.

use crate::error::{check_nonzero, check_positive, EncodeError};

/// Mapping between ego-centric image pixels and car-frame metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EgoFrame {
    /// Pixels a side.
    pub size: usize,
    /// Metres a pixel.
    pub pixel: f32,
}

impl EgoFrame {
    /// Checks `size` and `extent` and builds the frame.
    pub fn new(size: usize, extent: f32, what: &'static str) -> Result<Self, EncodeError> {
        check_nonzero(what, size)?;
        if size > i32::MAX as usize / 2 {
            return Err(EncodeError::InvalidParameter {
                name: "size",
                reason: "must be below 2^30 pixels",
            });
        }
        check_positive("extent", extent)?;
        Ok(Self {
            size,
            pixel: extent / size as f32,
        })
    }
}

/// `x.floor() as i32` (saturating, NaN to 0) without a call to `floor`, which is a library
/// call on CPUs without SSE4.1.
#[inline(always)]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    t - i32::from(x < t as f32)
}
