//! LiDAR scan encodings for world models.
//!
//! Three ways to turn a planar LiDAR scan into what a Dreamer-style world model sees or
//! reconstructs, plus a point image for looking at scans:
//!
//! | encoding | type | frame (64 x 64 defaults) | use |
//! |---|---|---|---|
//! | `lidar` | [`ScanVector`] | 1080 `f32`, `range / 15 - 0.5` | vector input |
//! | `lidaroccupancy` | [`OccupancyGrid`] | 64 x 64, 10 m x 10 m around the car | reconstruction target |
//! | `polarbarchart` | [`PolarBarChart`] | 64 angle columns x 64 distance rows, 0-15 m | image input and target |
//! | point image | [`LidarImage`] | 64 x 64, 30 m x 30 m around the car | visualisation |
//!
//! Each encoder is built once for a [`ScanGeometry`] (and a params struct with documented
//! defaults), precomputing its tables, and then writes frames into caller-provided buffers
//! without allocating. Images are generic over [`Pixel`]: `u8` (one byte a pixel; a 64 x 64
//! frame is 4096 bytes, so 10^6 frames take 4.1 GB) or `f32` in `[0, 1]`. [`encode_scans`],
//! [`encode_occupancy_batch`] and [`decode_polar_batch`] handle whole batches stored back to
//! back, on the rayon pool when large ([`Par`]).
//!
//! The agent's polar bar chart is [`PolarBarChartParams::agent`]: the paper's 64 x 64 linear
//! 0-15 m chart with min pooling, with an anti-aliased bar top so that the image varies
//! smoothly with range. [`PolarBarChartParams::default`] is the same chart with hard
//! (binary) bar tops.
//!
//! Conventions: rays follow ROS `LaserScan` (ray `i` at `angle_min + i * angle_increment`,
//! counter-clockwise, 0 = ahead); NaN and ±inf ranges are no returns, read as `range_max` and
//! counted in [`ScanStats`]; a wrong length, a negative range or an empty image is an
//! [`EncodeError`], never a panic. Ego-centric images put the car at the centre heading up.
//! The polar bar chart reads like the view through the windscreen: column 0 is the left end of
//! the field of view, the bottom row is 0 m.
//!
//! # Example
//! ```
//! use lidar_encode::{PolarBarChart, PolarBarChartParams, ScanGeometry};
//!
//! let geometry = ScanGeometry::default(); // F1TENTH: 1080 rays over 270°, 0.25-15 m
//! let chart = PolarBarChart::new(geometry, PolarBarChartParams::agent())?;
//!
//! // A wall 3 m away everywhere, except one ray with no return.
//! let mut scan = vec![3.0_f32; geometry.n_rays];
//! scan[500] = f32::NAN;
//!
//! let mut image = vec![0u8; chart.frame_len()]; // 64 * 64 = 4096 bytes
//! let stats = chart.encode(&scan, &mut image)?;
//! assert_eq!(stats.n_no_return, 1);
//!
//! // Bars are 3 / 15 * 64 = 12.8 px high: the bottom row is full, the top row empty.
//! assert_eq!(image[63 * 64], 255);
//! assert_eq!(image[0], 0);
//!
//! let mut ranges = vec![0.0_f32; 64];
//! chart.decode(&image, &mut ranges)?;
//! assert!(ranges.iter().all(|r| (r - 3.0).abs() < 0.01));
//! # Ok::<(), lidar_encode::EncodeError>(())
//! ```

mod batch;
mod ego;
mod error;
mod geometry;
mod lidar_image;
mod map;
mod occupancy;
mod pixel;
mod polar_bar_chart;
mod polar_params;
mod vector;

pub use batch::{
    decode_polar_batch, encode_occupancy_batch, encode_scans, Par, ScanEncoder, AUTO_PAR_MIN_FRAMES,
};
pub use error::EncodeError;
pub use geometry::{
    ScanGeometry, ScanStats, F1TENTH_FOV, F1TENTH_N_RAYS, F1TENTH_RANGE_MAX, F1TENTH_RANGE_MIN,
};
pub use lidar_image::{LidarImage, LidarImageParams};
pub use map::{MapView, Pose};
pub use occupancy::{OccupancyGrid, OccupancyParams, Sampling};
pub use pixel::Pixel;
pub use polar_bar_chart::PolarBarChart;
pub use polar_params::{BarEdge, DistanceScale, PolarBarChartParams, Pooling};
pub use vector::ScanVector;
