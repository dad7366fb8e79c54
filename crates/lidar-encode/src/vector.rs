//! The `lidar` observation: the scan as a normalised vector.
//!
//! Each range `r` becomes `r / range_max - 0.5`, which with the F1TENTH `range_max` of 15 m is
//! the `range / 15 - 0.5` preprocessing of the DreamerV1 racing baseline: values lie in
//! `[-0.5, 0.5]`, 0 m maps to -0.5 and no return to +0.5.

use crate::error::{check_len, EncodeError};
use crate::geometry::{ScanGeometry, ScanStats};

/// Encoder of the normalised scan vector (`range / range_max - 0.5`, one `f32` per ray).
#[derive(Debug, Clone)]
pub struct ScanVector {
    geometry: ScanGeometry,
    inv_range_max: f32,
}

impl ScanVector {
    /// Builds the encoder for scans of `geometry`.
    ///
    /// # Errors
    /// Any error of [`ScanGeometry::validate`].
    pub fn new(geometry: ScanGeometry) -> Result<Self, EncodeError> {
        geometry.validate()?;
        Ok(Self {
            geometry,
            inv_range_max: 1.0 / geometry.range_max,
        })
    }

    /// The geometry this encoder was built for.
    pub fn geometry(&self) -> &ScanGeometry {
        &self.geometry
    }

    /// Elements a frame takes: one per ray.
    pub fn frame_len(&self) -> usize {
        self.geometry.n_rays
    }

    /// Writes `range / range_max - 0.5` for each cleaned range (see
    /// [`ScanGeometry::clean_range`]) into `out` (`n_rays` elements).
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`], [`EncodeError::BufferLength`] or
    /// [`EncodeError::NegativeRange`].
    pub fn encode(&self, scan: &[f32], out: &mut [f32]) -> Result<ScanStats, EncodeError> {
        check_len("normalised scan", self.geometry.n_rays, out.len())?;
        let stats = self.geometry.check_scan(scan)?;
        for (&r, o) in scan.iter().zip(out.iter_mut()) {
            *o = self.geometry.clean_checked(r) * self.inv_range_max - 0.5;
        }
        Ok(stats)
    }

    /// Inverts [`encode`](Self::encode): writes `(v + 0.5) * range_max` for each value into
    /// `out`. Values outside `[-0.5, 0.5]` (e.g. a decoder's prediction) are not clamped.
    ///
    /// # Errors
    /// [`EncodeError::BufferLength`] when either slice does not have `n_rays` elements.
    pub fn decode(&self, vector: &[f32], out: &mut [f32]) -> Result<(), EncodeError> {
        check_len("normalised scan", self.geometry.n_rays, vector.len())?;
        check_len("decoded scan", self.geometry.n_rays, out.len())?;
        let range_max = self.geometry.range_max;
        for (&v, o) in vector.iter().zip(out.iter_mut()) {
            *o = (v + 0.5) * range_max;
        }
        Ok(())
    }
}
