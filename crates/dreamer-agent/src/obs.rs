//! Scan (and pose) → the world model's input and reconstruction target, per observation model.
//!
//! | model | input (encoder) | target (decoder) |
//! |---|---|---|
//! | `lidar` | 1080 rays, `range/15 − 0.5` | the same vector, unit-variance Normal |
//! | `lidaroccupancy` | the same vector | 64 × 64 occupancy crop of the track map, Bernoulli |
//! | `polarbarchart` | 64 × 64 anti-aliased polar bar chart in `[0, 1]` | the same image, Bernoulli |
//!
//! The replay stores only the scan (u16 millimetres) and the pose; images are drawn when a batch
//! is sampled (a 64 × 64 frame costs a few microseconds), which keeps a million steps in about
//! 2.2 GB instead of 6.3 GB.

use std::sync::Arc;

use lidar_encode::{
    MapView, OccupancyGrid, OccupancyParams, PolarBarChart, PolarBarChartParams, ScanGeometry,
    ScanVector,
};
use racing_sim::{EnvParams, Pose, Track};

use crate::{AgentError, ObsKind};

/// The encoders of one observation model, built once for a track and a LiDAR.
pub struct ObsCodec {
    kind: ObsKind,
    vector: ScanVector,
    chart: PolarBarChart,
    occupancy: OccupancyGrid,
    track: Arc<Track>,
    n_rays: usize,
}

/// The frame layout of an input or a target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// A vector of this many values.
    Vector(usize),
    /// A square single-channel image of this side.
    Image(usize),
}

impl Frame {
    /// Values per frame.
    pub fn len(self) -> usize {
        match self {
            Frame::Vector(n) => n,
            Frame::Image(s) => s * s,
        }
    }

    /// Whether a frame is empty (never, for valid configs).
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

fn encode_err(e: lidar_encode::EncodeError) -> AgentError {
    AgentError::Obs(e.to_string())
}

impl ObsCodec {
    /// The codec of `kind` for `env`'s LiDAR on `track`, with `image_size` px images.
    ///
    /// # Errors
    /// [`AgentError::Obs`] if the LiDAR or image size is unusable.
    pub fn new(
        kind: ObsKind,
        env: &EnvParams,
        track: Arc<Track>,
        image_size: usize,
    ) -> Result<Self, AgentError> {
        let l = &env.lidar;
        let geometry = ScanGeometry::from_fov(l.n_rays, l.fov, l.range_min, l.range_max);
        let chart = PolarBarChart::new(
            geometry,
            PolarBarChartParams {
                width: image_size,
                height: image_size,
                ..PolarBarChartParams::agent()
            },
        )
        .map_err(encode_err)?;
        let occupancy = OccupancyGrid::new(OccupancyParams {
            size: image_size,
            ..OccupancyParams::default()
        })
        .map_err(encode_err)?;
        Ok(ObsCodec {
            kind,
            vector: ScanVector::new(geometry).map_err(encode_err)?,
            chart,
            occupancy,
            track,
            n_rays: l.n_rays,
        })
    }

    /// The observation model.
    pub fn kind(&self) -> ObsKind {
        self.kind
    }

    /// Rays per scan.
    pub fn n_rays(&self) -> usize {
        self.n_rays
    }

    /// The track whose map the occupancy target is cut from.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// Layout of the encoder input.
    pub fn input_frame(&self) -> Frame {
        match self.kind {
            ObsKind::Lidar | ObsKind::Lidaroccupancy => Frame::Vector(self.n_rays),
            ObsKind::Polarbarchart => Frame::Image(self.chart.params().width),
        }
    }

    /// Layout of the reconstruction target.
    pub fn target_frame(&self) -> Frame {
        match self.kind {
            ObsKind::Lidar => Frame::Vector(self.n_rays),
            ObsKind::Lidaroccupancy => Frame::Image(self.occupancy.params().size),
            ObsKind::Polarbarchart => Frame::Image(self.chart.params().width),
        }
    }

    /// Writes the encoder input of `scan` (metres) into `out`: the normalised scan, or the chart
    /// centred on zero (pixels − ½, as DreamerV1 centres its images).
    ///
    /// # Errors
    /// [`AgentError::Obs`] for a scan of the wrong length or with negative ranges.
    pub fn input(&self, scan: &[f32], out: &mut [f32]) -> Result<(), AgentError> {
        match self.kind {
            ObsKind::Lidar | ObsKind::Lidaroccupancy => {
                self.vector.encode(scan, out).map_err(encode_err)?;
            }
            ObsKind::Polarbarchart => {
                self.chart.encode(scan, out).map_err(encode_err)?;
                out.iter_mut().for_each(|v| *v -= 0.5);
            }
        }
        Ok(())
    }

    /// Writes the reconstruction target of `scan` taken at `pose` into `out`.
    ///
    /// # Errors
    /// As [`ObsCodec::input`], and for a non-finite pose.
    pub fn target(&self, scan: &[f32], pose: Pose, out: &mut [f32]) -> Result<(), AgentError> {
        match self.kind {
            ObsKind::Lidar => self.input(scan, out),
            // The Bernoulli decoder's target: the chart's pixels in [0, 1], not centred.
            ObsKind::Polarbarchart => {
                self.chart.encode(scan, out).map_err(encode_err)?;
                Ok(())
            }
            ObsKind::Lidaroccupancy => {
                let map = MapView::from_grid_map(&self.track.drivable).map_err(encode_err)?;
                // The drivable raster holds 0/1; MapView reads any value above 0 as drivable.
                self.occupancy.encode(&map, pose, out).map_err(encode_err)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codec(kind: ObsKind) -> ObsCodec {
        let track = Arc::new(Track::load("austria").unwrap());
        ObsCodec::new(kind, &EnvParams::default(), track, 64).unwrap()
    }

    #[test]
    fn frames_follow_the_observation_model() {
        let lidar = codec(ObsKind::Lidar);
        assert_eq!(lidar.input_frame(), Frame::Vector(1080));
        assert_eq!(lidar.target_frame(), Frame::Vector(1080));
        let occ = codec(ObsKind::Lidaroccupancy);
        assert_eq!(occ.input_frame(), Frame::Vector(1080));
        assert_eq!(occ.target_frame(), Frame::Image(64));
        let chart = codec(ObsKind::Polarbarchart);
        assert_eq!(chart.input_frame(), Frame::Image(64));
        assert_eq!(chart.target_frame(), Frame::Image(64));
    }

    #[test]
    fn targets_are_in_range_and_occupancy_sees_the_track() {
        let occ = codec(ObsKind::Lidaroccupancy);
        let start = occ.track().start;
        let scan = vec![3.0; 1080];
        let mut grid = vec![0.0; 64 * 64];
        occ.target(&scan, start, &mut grid).unwrap();
        assert!(grid.iter().all(|v| (0.0..=1.0).contains(v)));
        // The car stands on the track: the centre pixel is drivable, and walls exist nearby.
        assert!(grid[32 * 64 + 32] > 0.5);
        assert!(grid.iter().any(|&v| v < 0.5));

        let chart = codec(ObsKind::Polarbarchart);
        let mut img = vec![0.0; 64 * 64];
        chart.target(&scan, start, &mut img).unwrap();
        // 3 m of 15 m: bars 12.8 px high.
        assert_eq!(img[63 * 64], 1.0);
        assert_eq!(img[0], 0.0);
        // The encoder sees the same chart centred on zero.
        let mut centred = vec![0.0; 64 * 64];
        chart.input(&scan, &mut centred).unwrap();
        assert!(centred.iter().zip(&img).all(|(c, t)| *c == t - 0.5));
        assert!(chart.input(&scan[..10], &mut img).is_err());
    }
}
