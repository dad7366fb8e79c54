//! Borrowed views of a track map and the pose of the car on it.

use crate::error::{check_nonzero, check_positive, EncodeError};

/// The pose of the car (its sensor) in the map frame: `racing_track`'s, the one pose type of the
/// workspace (x, y in metres, yaw in radians counter-clockwise from the map's +x axis).
pub use racing_track::Pose;

/// A borrowed, row-major grid map of the drivable area, laid out like a PNG or ROS map.
///
/// Row 0 is the top row (largest y). The pixel at `(row, col)` is the square of side
/// `resolution` centred at `x = origin.0 + (col + 0.5) * resolution`,
/// `y = origin.1 + (height - row - 0.5) * resolution`; so `origin` is the bottom-left corner
/// of the bottom-left pixel. A value above 0 is drivable.
#[derive(Debug, Clone, Copy)]
pub struct MapView<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    resolution: f32,
    origin: (f32, f32),
}

impl<'a> MapView<'a> {
    /// Wraps `data` (`width * height` pixels, row-major, row 0 = top).
    ///
    /// # Errors
    /// [`EncodeError::ZeroSize`] for an empty map, [`EncodeError::BufferLength`] when `data`
    /// does not hold `width * height` pixels, [`EncodeError::InvalidParameter`] for a
    /// non-positive resolution, a non-finite origin or more than `i32::MAX` pixels a side.
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        resolution: f32,
        origin: (f32, f32),
    ) -> Result<Self, EncodeError> {
        check_nonzero("map width", width)?;
        check_nonzero("map height", height)?;
        if width > i32::MAX as usize || height > i32::MAX as usize {
            return Err(EncodeError::InvalidParameter {
                name: "map size",
                reason: "must be below 2^31 pixels a side",
            });
        }
        crate::error::check_len("map", width * height, data.len())?;
        check_positive("resolution", resolution)?;
        if !(origin.0.is_finite() && origin.1.is_finite()) {
            return Err(EncodeError::InvalidParameter {
                name: "origin",
                reason: "must be finite",
            });
        }
        Ok(Self {
            data,
            width,
            height,
            resolution,
            origin,
        })
    }

    /// A view of a `racing_track` raster (a track's `drivable` map, 1 = drivable), which has
    /// the same layout.
    ///
    /// # Errors
    /// As [`MapView::new`].
    pub fn from_grid_map(map: &'a racing_track::GridMap) -> Result<Self, EncodeError> {
        Self::new(
            &map.data,
            map.width,
            map.height,
            map.resolution,
            (map.origin.x, map.origin.y),
        )
    }

    /// The pixels, row-major, row 0 = top.
    pub fn data(&self) -> &'a [u8] {
        self.data
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Side of a pixel, metres.
    pub fn resolution(&self) -> f32 {
        self.resolution
    }

    /// Map coordinates of the bottom-left corner of the bottom-left pixel, metres.
    pub fn origin(&self) -> (f32, f32) {
        self.origin
    }

    /// The `(row, col)` of the pixel containing the point `(x, y)`, or `None` outside the map.
    pub fn pixel_at(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let col = ((x - self.origin.0) / self.resolution).floor();
        let from_bottom = ((y - self.origin.1) / self.resolution).floor();
        let row = self.height as f32 - 1.0 - from_bottom;
        let inside =
            col >= 0.0 && col < self.width as f32 && row >= 0.0 && row < self.height as f32;
        inside.then_some((row as usize, col as usize))
    }

    /// 1.0 if the pixel at `(row, col)` is drivable, 0.0 if it is not or lies outside the map.
    #[inline(always)]
    pub(crate) fn drivable(&self, row: i32, col: i32) -> f32 {
        // Negative indices wrap to huge unsigned values and fail the bound check.
        let (r, c) = (row as u32 as usize, col as u32 as usize);
        if r < self.height && c < self.width && self.data[r * self.width + c] > 0 {
            1.0
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_map_is_viewed_with_its_layout() {
        let mut grid = racing_track::GridMap {
            width: 5,
            height: 4,
            resolution: 0.5,
            origin: Default::default(),
            data: vec![0; 20],
        };
        grid.origin.x = -2.0;
        grid.origin.y = -1.0;
        // Top row, last column: x in [0, 0.5), y in [0.5, 1).
        grid.data[4] = 1;
        let view = MapView::from_grid_map(&grid).unwrap();
        assert_eq!((view.width(), view.height()), (5, 4));
        assert_eq!(view.resolution(), 0.5);
        assert_eq!(view.origin(), (-2.0, -1.0));
        assert_eq!(view.data(), &grid.data[..]);
        assert_eq!(view.pixel_at(0.25, 0.75), Some((0, 4)));
        assert_eq!(view.drivable(0, 4), 1.0);
        grid.width = 0;
        assert!(MapView::from_grid_map(&grid).is_err());
    }
}
