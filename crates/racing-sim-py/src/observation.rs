//! The parts of an observation and the encoders that write them.
//!
//! | key | content | shape, dtype |
//! |---|---|---|
//! | `scan` | LiDAR ranges (m), ROS order (right to left), noise applied | `(n_rays,)` float32 in `[range_min, range_max]` |
//! | `polar_bar_chart` | the agent's anti-aliased polar bar chart of the scan (`lidar-encode`) | `(size, size, 1)` uint8 |
//! | `occupancy` | ego-centric crop of the drivable map, 10 m a side, car at the centre heading up | `(size, size, 1)` uint8 |
//!
//! The images are the ones the dreamer agent builds (`PolarBarChartParams::agent()` and the
//! default `OccupancyParams`), in `lidar-encode`'s compact `u8` form (255 = 1.0).

use lidar_encode::{
    MapView, OccupancyGrid, OccupancyParams, PolarBarChart, PolarBarChartParams, ScanGeometry,
};
use racing_sim::{EnvParams, Obs, Track};

use crate::error::PyEnvError;

/// The observation keys, in the order they appear in a `Dict` observation.
pub const KEYS: [&str; 3] = ["scan", "polar_bar_chart", "occupancy"];

/// Which parts an observation has, and their encoders.
#[derive(Clone, Debug)]
pub struct ObsEncoder {
    scan: bool,
    chart: Option<PolarBarChart>,
    occupancy: Option<OccupancyGrid>,
    n_rays: usize,
    image_size: usize,
}

/// One environment's slot in the output buffers; a part the observation lacks has an empty slice.
pub struct ObsRow<'a> {
    /// `n_rays` ranges.
    pub scan: &'a mut [f32],
    /// `image_size²` chart pixels.
    pub chart: &'a mut [u8],
    /// `image_size²` occupancy pixels.
    pub occupancy: &'a mut [u8],
}

impl ObsRow<'_> {
    /// The same row, borrowed again (encoding consumes a row).
    pub fn reborrow(&mut self) -> ObsRow<'_> {
        ObsRow {
            scan: &mut *self.scan,
            chart: &mut *self.chart,
            occupancy: &mut *self.occupancy,
        }
    }
}

impl ObsEncoder {
    /// Encoders for the parts named in `keys` (each of [`KEYS`], at most once) with square
    /// images of `image_size` pixels a side.
    pub fn new(keys: &[String], image_size: usize, env: &EnvParams) -> Result<Self, PyEnvError> {
        let bad = |why: String| Err(PyEnvError::Argument(why));
        if keys.is_empty() {
            return bad(format!(
                "obs: name at least one of {KEYS:?} (a single name gives a Box observation, \
                 several a Dict)"
            ));
        }
        for (i, key) in keys.iter().enumerate() {
            if !KEYS.contains(&key.as_str()) {
                return bad(format!(
                    "obs: unknown key {key:?}; expected some of {KEYS:?}"
                ));
            }
            if keys[..i].contains(key) {
                return bad(format!("obs: {key:?} is named twice"));
            }
        }
        let wants = |k: &str| keys.iter().any(|x| x == k);
        let l = &env.lidar;
        if wants("polar_bar_chart") && !(1..=l.n_rays).contains(&image_size) {
            return bad(format!(
                "image_size: the polar bar chart needs 1 to n_rays = {} columns, got {image_size}",
                l.n_rays
            ));
        }
        if image_size == 0 || image_size > 1024 {
            return bad(format!(
                "image_size: must be 1 to 1024 pixels, got {image_size}"
            ));
        }
        let encode_err = |e: lidar_encode::EncodeError| PyEnvError::Argument(e.to_string());
        let chart = if wants("polar_bar_chart") {
            let geometry = ScanGeometry::from_fov(l.n_rays, l.fov, l.range_min, l.range_max);
            let params = PolarBarChartParams {
                width: image_size,
                height: image_size,
                ..PolarBarChartParams::agent()
            };
            Some(PolarBarChart::new(geometry, params).map_err(encode_err)?)
        } else {
            None
        };
        let occupancy = if wants("occupancy") {
            let params = OccupancyParams {
                size: image_size,
                ..OccupancyParams::default()
            };
            Some(OccupancyGrid::new(params).map_err(encode_err)?)
        } else {
            None
        };
        Ok(ObsEncoder {
            scan: wants("scan"),
            chart,
            occupancy,
            n_rays: l.n_rays,
            image_size,
        })
    }

    /// Whether the observation has the scan.
    pub fn has_scan(&self) -> bool {
        self.scan
    }

    /// Whether the observation has the polar bar chart.
    pub fn has_chart(&self) -> bool {
        self.chart.is_some()
    }

    /// Whether the observation has the occupancy crop.
    pub fn has_occupancy(&self) -> bool {
        self.occupancy.is_some()
    }

    /// Rays per scan.
    pub fn n_rays(&self) -> usize {
        self.n_rays
    }

    /// Pixels a side of the images.
    pub fn image_size(&self) -> usize {
        self.image_size
    }

    /// Values of each part per environment: `(scan, chart, occupancy)`, 0 for absent parts.
    pub fn lens(&self) -> (usize, usize, usize) {
        let image = self.image_size * self.image_size;
        (
            if self.scan { self.n_rays } else { 0 },
            if self.chart.is_some() { image } else { 0 },
            if self.occupancy.is_some() { image } else { 0 },
        )
    }

    /// Writes the parts of `obs` (taken on `track`) into `row`.
    pub fn encode(&self, track: &Track, obs: &Obs, row: ObsRow<'_>) -> Result<(), PyEnvError> {
        let encode_err = |e: lidar_encode::EncodeError| PyEnvError::Argument(e.to_string());
        if self.scan {
            row.scan.copy_from_slice(&obs.scan);
        }
        if let Some(chart) = &self.chart {
            chart.encode(&obs.scan, row.chart).map_err(encode_err)?;
        }
        if let Some(grid) = &self.occupancy {
            let map = MapView::from_grid_map(&track.drivable).map_err(encode_err)?;
            grid.encode(&map, obs.pose, row.occupancy)
                .map_err(encode_err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use racing_sim::{EpisodeMode, RacingEnv};

    use super::*;

    fn keys(k: &[&str]) -> Vec<String> {
        k.iter().map(|s| s.to_string()).collect()
    }

    fn error(k: &[&str], size: usize) -> String {
        ObsEncoder::new(&keys(k), size, &EnvParams::default())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_keys_and_sizes_are_named() {
        assert!(error(&[], 64).contains("name at least one"));
        assert!(error(&["scan", "lidar"], 64).contains("unknown key \"lidar\""));
        assert!(error(&["scan", "scan"], 64).contains("named twice"));
        assert!(error(&["polar_bar_chart"], 0).contains("image_size"));
        assert!(error(&["polar_bar_chart"], 2000).contains("n_rays = 1080"));
        assert!(error(&["occupancy"], 5000).contains("1 to 1024"));
    }

    #[test]
    fn images_are_the_agents_encodings_of_the_scan_and_pose() {
        let track = Arc::new(Track::load("austria").unwrap());
        let params = EnvParams::default();
        let mut env = RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Eval).unwrap();
        let obs = env.reset(Some(3));
        let all = keys(&KEYS);
        let enc = ObsEncoder::new(&all, 64, &params).unwrap();
        assert_eq!(enc.lens(), (1080, 4096, 4096));
        let (mut scan, mut chart, mut occ) = (vec![0.0; 1080], vec![0u8; 4096], vec![0u8; 4096]);
        let row = ObsRow {
            scan: &mut scan,
            chart: &mut chart,
            occupancy: &mut occ,
        };
        enc.encode(&track, &obs, row).unwrap();
        assert_eq!(scan, obs.scan);
        // The chart's bottom row is full (every range is above 0.25 m); the car stands on the
        // track (centre of the crop drivable) with walls within 5 m.
        assert!(chart[63 * 64..].iter().all(|&p| p == 255));
        assert_eq!(occ[32 * 64 + 32], 255);
        assert!(occ.contains(&0));

        let direct =
            PolarBarChart::new(ScanGeometry::default(), PolarBarChartParams::agent()).unwrap();
        let mut expected = vec![0u8; 4096];
        direct.encode(&obs.scan, &mut expected).unwrap();
        assert_eq!(chart, expected);
    }
}
