//! Parameters of the Cartesian polar bar chart.

use crate::error::{check_nonzero, check_positive, EncodeError};

/// How the rays that fall into one column are reduced to the column's range.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Pooling {
    /// The nearest return in the column: an obstacle seen by a single ray is never lost, which
    /// is the safe choice for collision avoidance. Default.
    #[default]
    Min,
    /// The mean of the column's ranges: smoother, but a thin obstacle is blurred away.
    Mean,
    /// The farthest return in the column: shows gaps (openings) rather than obstacles.
    Max,
}

/// How distance maps to bar height.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum DistanceScale {
    /// Height proportional to distance: `u = r / max_distance`. Default; the paper's chart, and
    /// every pixel row covers the same `max_distance / height` metres.
    #[default]
    Linear,
    /// `u = sqrt(r / max_distance)`: more rows for near obstacles.
    Sqrt,
    /// `u = ln(1 + r / knee) / ln(1 + max_distance / knee)`: roughly linear below `knee` and
    /// logarithmic above it.
    Log {
        /// Distance, metres, where the scale turns from linear to logarithmic; positive.
        knee: f32,
    },
}

impl DistanceScale {
    /// Maps a distance in `[0, max_distance]` metres to a height fraction in `[0, 1]`.
    #[inline(always)]
    pub fn to_unit(self, distance: f32, max_distance: f32) -> f32 {
        let x = distance / max_distance;
        match self {
            Self::Linear => x,
            Self::Sqrt => x.sqrt(),
            Self::Log { knee } => (distance / knee).ln_1p() / (max_distance / knee).ln_1p(),
        }
    }

    /// Inverts [`to_unit`](Self::to_unit): maps a height fraction in `[0, 1]` back to metres.
    pub fn from_unit(self, unit: f32, max_distance: f32) -> f32 {
        match self {
            Self::Linear => unit * max_distance,
            Self::Sqrt => unit * unit * max_distance,
            Self::Log { knee } => (unit * (max_distance / knee).ln_1p()).exp_m1() * knee,
        }
    }
}

/// How the top of each bar is drawn.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum BarEdge {
    /// A pixel is full when the bar covers at least half of it, empty otherwise: a binary
    /// image (0/255) whose bar heights are the range rounded to whole pixels. Default; the
    /// paper's chart.
    #[default]
    Hard,
    /// Full pixels below the bar top and one partial pixel at the top whose value is the
    /// fraction of it the bar covers. The image then changes smoothly (not in one-pixel jumps)
    /// as a range changes, and the range is recoverable to 1/255 of a pixel. Recommended for
    /// the agent's input and reconstruction target (see [`PolarBarChartParams::agent`]).
    AntiAliased,
}

/// Layout of the Cartesian polar bar chart.
///
/// Columns are angle bins read like the view through the windscreen: column 0 is the car's
/// left end of the field of view (+135° for the F1TENTH scan) and the last column the right end.
/// Rows are distance: row 0 (top) is `max_distance`, the bottom edge is 0 m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolarBarChartParams {
    /// Number of columns (angle bins), at most the number of rays. Default 64.
    pub width: usize,
    /// Number of rows (distance levels), at most 2^20. Default 64.
    pub height: usize,
    /// Distance at the top edge of the chart, metres; longer ranges fill the column. Default 15
    /// (the F1TENTH sensor's maximum range).
    pub max_distance: f32,
    /// Reduction of the rays of one column. Default [`Pooling::Min`].
    pub pooling: Pooling,
    /// Distance to height mapping. Default [`DistanceScale::Linear`].
    pub scale: DistanceScale,
    /// Drawing of the bar tops. Default [`BarEdge::Hard`].
    pub edge: BarEdge,
}

impl Default for PolarBarChartParams {
    fn default() -> Self {
        Self {
            width: 64,
            height: 64,
            max_distance: 15.0,
            pooling: Pooling::Min,
            scale: DistanceScale::Linear,
            edge: BarEdge::Hard,
        }
    }
}

impl PolarBarChartParams {
    /// The set-up the agent uses: the defaults (64 x 64, 0 to 15 m, linear, min pooling) with an
    /// anti-aliased bar top, so that the image, and the reconstruction loss on it, vary smoothly
    /// with range instead of in 0.23 m steps.
    pub fn agent() -> Self {
        Self {
            edge: BarEdge::AntiAliased,
            ..Self::default()
        }
    }

    /// Number of elements of one image (`width * height`).
    pub fn frame_len(&self) -> usize {
        self.width * self.height
    }

    /// Checks sizes and the distance range (the ray count is checked by the encoder).
    pub fn validate(&self) -> Result<(), EncodeError> {
        check_nonzero("polar bar chart width", self.width)?;
        check_nonzero("polar bar chart height", self.height)?;
        if self.height > 1 << 20 {
            return Err(EncodeError::InvalidParameter {
                name: "height",
                reason: "must be at most 2^20 rows",
            });
        }
        check_positive("max_distance", self.max_distance)?;
        if let DistanceScale::Log { knee } = self.scale {
            check_positive("knee", knee)?;
        }
        Ok(())
    }
}
