//! The `polarbarchart` observation: the Cartesian polar bar chart of the paper's Section 3.1.
//!
//! The scan's rays are split into `width` columns of consecutive rays (as equal in count as
//! integer division allows, so each column spans the same angle up to one ray). Each column's
//! rays are pooled into one range, and the column is filled from the bottom edge (0 m) up to the
//! height of that range. Because a column is a fixed set of rays, turning the car by one
//! column's worth of rays moves every bar by exactly one column (the shift property, eq. 5).

use crate::error::{check_len, EncodeError};
use crate::geometry::{ScanGeometry, ScanStats};
use crate::pixel::Pixel;
use crate::polar_params::{BarEdge, PolarBarChartParams, Pooling};

/// Columns processed per pass; bounds the stack scratch so encoding never allocates.
const CHUNK: usize = 128;

/// Encoder (and decoder) of the Cartesian polar bar chart for one scan geometry and layout.
///
/// Built once with [`new`](Self::new), which precomputes the rays of every column; encoding
/// is then allocation-free and can be shared between threads.
#[derive(Debug, Clone)]
pub struct PolarBarChart {
    geometry: ScanGeometry,
    params: PolarBarChartParams,
    /// For each column, left to right, the half-open range of ray indices it pools.
    columns: Vec<(u32, u32)>,
}

impl PolarBarChart {
    /// Builds the encoder.
    ///
    /// # Errors
    /// Any error of [`ScanGeometry::validate`] or [`PolarBarChartParams::validate`], and
    /// [`EncodeError::InvalidParameter`] when there are more columns than rays.
    pub fn new(geometry: ScanGeometry, params: PolarBarChartParams) -> Result<Self, EncodeError> {
        geometry.validate()?;
        params.validate()?;
        let n = geometry.n_rays;
        let w = params.width;
        if w > n {
            return Err(EncodeError::InvalidParameter {
                name: "width",
                reason: "must not exceed the number of rays",
            });
        }
        if n > u32::MAX as usize {
            return Err(EncodeError::InvalidParameter {
                name: "n_rays",
                reason: "must fit in 32 bits",
            });
        }
        // Column c takes the c-th run of rays counted from the left end (the last ray).
        let start = |c: usize| c * n / w;
        let columns = (0..w)
            .map(|c| ((n - start(c + 1)) as u32, (n - start(c)) as u32))
            .collect();
        Ok(Self {
            geometry,
            params,
            columns,
        })
    }

    /// The scan geometry.
    pub fn geometry(&self) -> &ScanGeometry {
        &self.geometry
    }

    /// The chart layout.
    pub fn params(&self) -> &PolarBarChartParams {
        &self.params
    }

    /// Elements of one image: `width * height` (4096 at 64 x 64, i.e. 4096 bytes as `u8`).
    pub fn frame_len(&self) -> usize {
        self.params.frame_len()
    }

    /// The ray indices pooled into column `col` (0 = left end of the field of view).
    ///
    /// # Panics
    /// If `col >= width`.
    #[track_caller]
    pub fn column_rays(&self, col: usize) -> core::ops::Range<usize> {
        let (lo, hi) = self.columns[col];
        lo as usize..hi as usize
    }

    /// The mean angle of the rays of column `col`, radians counter-clockwise from ahead.
    ///
    /// # Panics
    /// If `col >= width`.
    #[track_caller]
    pub fn column_angle(&self, col: usize) -> f32 {
        let r = self.column_rays(col);
        0.5 * (self.geometry.ray_angle(r.start) + self.geometry.ray_angle(r.end - 1))
    }

    /// Pools one column of a scan that passed [`ScanGeometry::check_scan`], clamped to
    /// `[0, max_distance]`.
    #[inline(always)]
    fn pool(&self, scan: &[f32], col: usize) -> f32 {
        let (lo, hi) = self.columns[col];
        let rays = &scan[lo as usize..hi as usize];
        let range_max = self.geometry.range_max;
        let clean = |r: f32| self.geometry.clean_checked(r);
        let pooled = match self.params.pooling {
            Pooling::Min => rays.iter().fold(range_max, |acc, &r| acc.min(clean(r))),
            Pooling::Max => rays.iter().fold(0.0, |acc: f32, &r| acc.max(clean(r))),
            Pooling::Mean => rays.iter().map(|&r| clean(r)).sum::<f32>() / rays.len() as f32,
        };
        pooled.min(self.params.max_distance)
    }

    /// Writes the pooled range of every column (left to right, metres, clamped to
    /// `[0, max_distance]`) into `out` (`width` elements). These are the ranges the chart draws.
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`], [`EncodeError::BufferLength`] or
    /// [`EncodeError::NegativeRange`].
    pub fn pool_columns(&self, scan: &[f32], out: &mut [f32]) -> Result<ScanStats, EncodeError> {
        check_len("column ranges", self.params.width, out.len())?;
        let stats = self.geometry.check_scan(scan)?;
        for (col, o) in out.iter_mut().enumerate() {
            *o = self.pool(scan, col);
        }
        Ok(stats)
    }

    /// Encodes one scan into `out` (`width * height` elements, row-major, row 0 = top =
    /// `max_distance`, column 0 = left end of the field of view).
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`], [`EncodeError::BufferLength`] or
    /// [`EncodeError::NegativeRange`]; NaN and ±inf ranges are not errors but no returns,
    /// counted in the returned [`ScanStats`].
    pub fn encode<T: Pixel>(&self, scan: &[f32], out: &mut [T]) -> Result<ScanStats, EncodeError> {
        check_len("polar bar chart image", self.frame_len(), out.len())?;
        let stats = self.geometry.check_scan(scan)?;
        let mut ranges = [0.0f32; CHUNK];
        for c0 in (0..self.params.width).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(self.params.width);
            for (k, r) in ranges[..c1 - c0].iter_mut().enumerate() {
                *r = self.pool(scan, c0 + k);
            }
            self.draw_chunk(&ranges[..c1 - c0], c0, out);
        }
        Ok(stats)
    }

    /// Draws a chart from column ranges (metres, left to right, `width` elements) instead of a
    /// scan, e.g. from [`pool_columns`](Self::pool_columns) or [`decode`](Self::decode). Ranges
    /// are clamped to `[0, max_distance]`; NaN draws an empty column.
    ///
    /// # Errors
    /// [`EncodeError::BufferLength`] for wrong lengths.
    pub fn draw_columns<T: Pixel>(&self, ranges: &[f32], out: &mut [T]) -> Result<(), EncodeError> {
        check_len("column ranges", self.params.width, ranges.len())?;
        check_len("polar bar chart image", self.frame_len(), out.len())?;
        for (chunk_idx, chunk) in ranges.chunks(CHUNK).enumerate() {
            self.draw_chunk(chunk, chunk_idx * CHUNK, out);
        }
        Ok(())
    }

    /// Draws the columns `c0..c0 + ranges.len()` of the image.
    #[inline(always)]
    fn draw_chunk<T: Pixel>(&self, ranges: &[f32], c0: usize, out: &mut [T]) {
        let (w, h) = (self.params.width, self.params.height);
        let max_d = self.params.max_distance;
        // Column k is full in its `full` bottom rows and holds `top` in the row above them.
        let mut bars = [T::Bar::default(); CHUNK];
        for (bar, &r) in bars.iter_mut().zip(ranges) {
            let r = r.clamp(0.0, max_d);
            let px = self.params.scale.to_unit(r, max_d) * h as f32;
            // `as i32` saturates (NaN to 0), and `px` is at most `h`.
            *bar = match self.params.edge {
                BarEdge::Hard => T::bar((px + 0.5) as i32, T::ZERO),
                BarEdge::AntiAliased => {
                    let whole = px as i32;
                    T::bar(whole, T::from_unit(px - whole as f32))
                }
            };
        }
        let bars = &bars[..ranges.len()];
        for row in 0..h {
            let start = row * w + c0;
            // Rows counted from the bottom edge.
            T::fill_row(
                (h - 1 - row) as i32,
                bars,
                &mut out[start..start + bars.len()],
            );
        }
    }

    /// Recovers the range of every column from a chart image (`width * height` elements) into
    /// `out` (`width` elements, metres, left to right).
    ///
    /// The bar height is the sum of the column's pixel values, so the decoder reads both edge
    /// styles and is tolerant to a reconstruction's soft values. For a [`BarEdge::Hard`] chart
    /// the result is within half a pixel of the pooled range; for [`BarEdge::AntiAliased`]
    /// within half a level of the pixel type (1/510 of a pixel for `u8`).
    ///
    /// # Errors
    /// [`EncodeError::BufferLength`] for wrong lengths.
    pub fn decode<T: Pixel>(&self, image: &[T], out: &mut [f32]) -> Result<(), EncodeError> {
        check_len("polar bar chart image", self.frame_len(), image.len())?;
        check_len("column ranges", self.params.width, out.len())?;
        let (w, h) = (self.params.width, self.params.height);
        out.fill(0.0);
        for line in image.chunks_exact(w) {
            for (acc, &px) in out.iter_mut().zip(line) {
                *acc += px.to_unit();
            }
        }
        let max_d = self.params.max_distance;
        for acc in out.iter_mut() {
            *acc = self.params.scale.from_unit(*acc / h as f32, max_d);
        }
        Ok(())
    }
}
