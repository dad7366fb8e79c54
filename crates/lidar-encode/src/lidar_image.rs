//! The rasterised LiDAR observation: each return plotted as a point around the car.
//!
//! The image is ego-centric like the occupancy crop (car at the centre, heading up, column 0
//! on the car's left), and each ray whose cleaned range is below `range_max` sets the pixel
//! containing its hit point to full. It is meant for looking at and as an optional image input.

use crate::ego::EgoFrame;
use crate::error::{check_len, EncodeError};
use crate::geometry::{ScanGeometry, ScanStats};
use crate::pixel::Pixel;

/// Layout of the LiDAR point image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarImageParams {
    /// Pixels a side of the square image. Default 64.
    pub size: usize,
    /// Metres a side covered by the image, centred on the car. Default 30, twice the F1TENTH
    /// maximum range, so every return is inside the image (about 0.47 m a pixel at 64 px).
    pub extent: f32,
    /// Whether rays at `range_max` (no return, or clamped) are drawn too, as a circle of
    /// points at maximum range. Default false: only real hits are drawn.
    pub draw_max_range: bool,
}

impl Default for LidarImageParams {
    fn default() -> Self {
        Self {
            size: 64,
            extent: 30.0,
            draw_max_range: false,
        }
    }
}

/// Encoder of the LiDAR point image for one scan geometry.
#[derive(Debug, Clone)]
pub struct LidarImage {
    geometry: ScanGeometry,
    params: LidarImageParams,
    /// `(cos, sin)` of every ray angle, divided by the pixel size.
    directions: Vec<(f32, f32)>,
}

impl LidarImage {
    /// Builds the encoder, precomputing the ray directions.
    ///
    /// # Errors
    /// Any error of [`ScanGeometry::validate`], [`EncodeError::ZeroSize`] for `size == 0`,
    /// [`EncodeError::InvalidParameter`] for a non-positive extent.
    pub fn new(geometry: ScanGeometry, params: LidarImageParams) -> Result<Self, EncodeError> {
        geometry.validate()?;
        let frame = EgoFrame::new(params.size, params.extent, "lidar image size")?;
        let directions = (0..geometry.n_rays)
            .map(|i| {
                let (s, c) = f64::from(geometry.ray_angle(i)).sin_cos();
                let inv_pixel = 1.0 / f64::from(frame.pixel);
                ((c * inv_pixel) as f32, (s * inv_pixel) as f32)
            })
            .collect();
        Ok(Self {
            geometry,
            params,
            directions,
        })
    }

    /// The scan geometry.
    pub fn geometry(&self) -> &ScanGeometry {
        &self.geometry
    }

    /// The layout.
    pub fn params(&self) -> &LidarImageParams {
        &self.params
    }

    /// Elements of one image: `size * size`.
    pub fn frame_len(&self) -> usize {
        self.params.size * self.params.size
    }

    /// Clears `out` (`size * size` elements, row-major, row 0 = ahead) and plots the scan.
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`], [`EncodeError::BufferLength`] or
    /// [`EncodeError::NegativeRange`].
    pub fn encode<T: Pixel>(&self, scan: &[f32], out: &mut [T]) -> Result<ScanStats, EncodeError> {
        check_len("lidar image", self.frame_len(), out.len())?;
        let stats = self.geometry.check_scan(scan)?;
        out.fill(T::ZERO);
        let range_max = self.geometry.range_max;
        let size = self.params.size;
        let (size_f, half) = (size as f32, 0.5 * size as f32);
        for (&r, &(cos, sin)) in scan.iter().zip(&self.directions) {
            let r = self.geometry.clean_checked(r);
            if r >= range_max && !self.params.draw_max_range {
                continue;
            }
            // Pixel coordinates of the hit, the car at the centre.
            let row = half - r * cos;
            let col = half - r * sin;
            // For non-negative values truncation is the floor.
            if row >= 0.0 && row < size_f && col >= 0.0 && col < size_f {
                // Through `i32`: f32 to `usize` conversions are slow on x86-64.
                out[row as i32 as usize * size + col as i32 as usize] = T::ONE;
            }
        }
        Ok(stats)
    }
}
