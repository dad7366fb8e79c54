//! The `lidaroccupancy` target: an ego-centric crop of the drivable area.
//!
//! Every output pixel samples the map directly at its own position in the map frame (no
//! rotate-then-crop of a large image), so the crop is exact for any pose. The car sits at the
//! image centre heading up: row 0 is ahead, column 0 is the car's left. Map pixels outside the
//! map count as not drivable.

use crate::ego::{floor_i32, EgoFrame};
use crate::error::{check_len, EncodeError};
use crate::map::{MapView, Pose};
use crate::pixel::Pixel;

/// How an output pixel samples the map.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Sampling {
    /// The map pixel containing the output pixel's centre: a binary crop.
    Nearest,
    /// Bilinear interpolation between the four map pixel centres around the output pixel's
    /// centre. Default: cheap, smooth under motion, exact where the map is uniform.
    #[default]
    Bilinear,
    /// The mean of an `n x n` grid of nearest samples spread over the output pixel: the
    /// fraction of the pixel's area that is drivable, to `1 / n²`.
    Area {
        /// Samples per side; at least 1.
        n: u32,
    },
}

/// Layout of the occupancy crop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OccupancyParams {
    /// Pixels a side of the square image. Default 64.
    pub size: usize,
    /// Metres a side covered by the image, centred on the car. Default 10 (so about
    /// 0.156 m a pixel at 64 px).
    pub extent: f32,
    /// How the map is sampled. Default [`Sampling::Bilinear`].
    pub sampling: Sampling,
}

impl Default for OccupancyParams {
    fn default() -> Self {
        Self {
            size: 64,
            extent: 10.0,
            sampling: Sampling::Bilinear,
        }
    }
}

/// Encoder of the ego-centric occupancy crop; 1 (255 as `u8`) = drivable.
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    params: OccupancyParams,
    frame: EgoFrame,
}

impl OccupancyGrid {
    /// Builds the encoder.
    ///
    /// # Errors
    /// [`EncodeError::ZeroSize`] for `size == 0` and [`EncodeError::InvalidParameter`] for a
    /// non-positive extent or `Area { n: 0 }`.
    pub fn new(params: OccupancyParams) -> Result<Self, EncodeError> {
        let frame = EgoFrame::new(params.size, params.extent, "occupancy image size")?;
        if params.sampling == (Sampling::Area { n: 0 }) {
            return Err(EncodeError::InvalidParameter {
                name: "sampling",
                reason: "area sampling needs n >= 1",
            });
        }
        Ok(Self { params, frame })
    }

    /// The layout.
    pub fn params(&self) -> &OccupancyParams {
        &self.params
    }

    /// Elements of one image: `size * size` (4096 at 64 x 64).
    pub fn frame_len(&self) -> usize {
        self.params.size * self.params.size
    }

    /// Writes the crop of `map` around `pose` into `out` (`size * size` elements, row-major,
    /// row 0 = ahead of the car).
    ///
    /// # Errors
    /// [`EncodeError::BufferLength`] for a wrong `out`, [`EncodeError::InvalidParameter`] for
    /// a non-finite pose.
    pub fn encode<T: Pixel>(
        &self,
        map: &MapView<'_>,
        pose: Pose,
        out: &mut [T],
    ) -> Result<(), EncodeError> {
        check_len("occupancy image", self.frame_len(), out.len())?;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
            return Err(EncodeError::InvalidParameter {
                name: "pose",
                reason: "must be finite",
            });
        }
        let to_map = ToMap::new(map, pose, &self.frame);
        let size = self.params.size;
        for (row, line) in out.chunks_exact_mut(size).enumerate() {
            let r = row as f32;
            match self.params.sampling {
                Sampling::Nearest => {
                    for (col, px) in line.iter_mut().enumerate() {
                        *px = T::from_unit(to_map.nearest(map, r, col as f32));
                    }
                }
                Sampling::Bilinear => {
                    for (col, px) in line.iter_mut().enumerate() {
                        *px = T::from_unit(to_map.bilinear(map, r, col as f32));
                    }
                }
                Sampling::Area { n } => {
                    let step = 1.0 / n as f32;
                    for (col, px) in line.iter_mut().enumerate() {
                        let c = col as f32;
                        let mut sum = 0.0;
                        for i in 0..n {
                            let sr = r + (i as f32 + 0.5) * step - 0.5;
                            for j in 0..n {
                                let sc = c + (j as f32 + 0.5) * step - 0.5;
                                sum += to_map.nearest(map, sr, sc);
                            }
                        }
                        *px = T::from_unit(sum * step * step);
                    }
                }
            }
        }
        Ok(())
    }
}

/// Output image coordinates to continuous map pixel coordinates `(u, v)`, in which the centre
/// of map pixel `(row, col)` is at `(v, u) = (row, col)`: an affine map.
struct ToMap {
    /// `u` and `v` at the car (the image centre).
    u0: f32,
    v0: f32,
    /// Image row and column of the car.
    centre: f32,
    /// Derivatives of `u` and `v` along image rows and columns.
    du_row: f32,
    du_col: f32,
    dv_row: f32,
    dv_col: f32,
}

impl ToMap {
    fn new(map: &MapView<'_>, pose: Pose, frame: &EgoFrame) -> Self {
        let inv_res = 1.0 / map.resolution();
        let (ox, oy) = map.origin();
        // Map pixels per image pixel, along the car's heading and its left.
        let k = frame.pixel * inv_res;
        let (sin, cos) = pose.yaw.sin_cos();
        // Down an image row the point moves backwards; right along a column it moves to the
        // car's right. Map `v` grows downwards (towards smaller y).
        Self {
            u0: (pose.x - ox) * inv_res - 0.5,
            v0: map.height() as f32 - (pose.y - oy) * inv_res - 0.5,
            centre: 0.5 * frame.size as f32 - 0.5,
            du_row: -k * cos,
            du_col: k * sin,
            dv_row: k * sin,
            dv_col: k * cos,
        }
    }

    /// Map coordinates of the image point `(row, col)` (pixel centres at integers).
    #[inline(always)]
    fn uv(&self, row: f32, col: f32) -> (f32, f32) {
        let (r, c) = (row - self.centre, col - self.centre);
        (
            self.u0 + r * self.du_row + c * self.du_col,
            self.v0 + r * self.dv_row + c * self.dv_col,
        )
    }

    #[inline(always)]
    fn nearest(&self, map: &MapView<'_>, row: f32, col: f32) -> f32 {
        let (u, v) = self.uv(row, col);
        // Saturating conversions keep far-away points outside the map.
        map.drivable(floor_i32(v + 0.5), floor_i32(u + 0.5))
    }

    #[inline(always)]
    fn bilinear(&self, map: &MapView<'_>, row: f32, col: f32) -> f32 {
        let (u, v) = self.uv(row, col);
        let (c, r) = (floor_i32(u), floor_i32(v));
        let (fu, fv) = (u - c as f32, v - r as f32);
        let w = map.width();
        let (a, b, d, e) = if (c as u32 as usize) < w - 1 && (r as u32 as usize) < map.height() - 1
        {
            // All four neighbours inside: one bounds check.
            let i = r as usize * w + c as usize;
            let px = |j: usize| f32::from(u8::from(map.data()[j] > 0));
            (px(i), px(i + 1), px(i + w), px(i + w + 1))
        } else {
            let (c1, r1) = (c.saturating_add(1), r.saturating_add(1));
            (
                map.drivable(r, c),
                map.drivable(r, c1),
                map.drivable(r1, c),
                map.drivable(r1, c1),
            )
        };
        let top = a + (b - a) * fu;
        let bottom = d + (e - d) * fu;
        top + (bottom - top) * fv
    }
}
