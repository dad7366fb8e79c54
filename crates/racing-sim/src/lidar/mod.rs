//! The 2D LiDAR: 1080 rays over 270°, cast against the wall segments.
//!
//! Ray order follows ROS `sensor_msgs/LaserScan` by default ([`ScanLayout::Ros`]): ray `i` points
//! at `angle_min + i · angle_increment` in the sensor frame, counter-clockwise from the car's right
//! (`angle_min = −fov/2`) to its left (`+fov/2`), 0 = straight ahead; both ends are included, so
//! `angle_increment = fov / (n_rays − 1)`. [`ScanLayout::RacecarGym`] and
//! [`ScanLayout::RacecarGymMaster`] reproduce racecar_gym's own scans instead, for comparison with
//! it and for policies trained there (see [`ScanLayout`]); [`LidarParams::ray_angle`] describes
//! every layout.
//!
//! Two casters give the same ranges: [`SegmentCaster`], the fast one the simulator uses, which
//! rasterises each wall segment into the angular range buffer (a 1D z-buffer), and
//! [`ParryCaster`], parry's BVH ray cast on polyline shapes, kept as the reference for tests and
//! benchmarks.

mod parry_caster;
mod segment_caster;

pub use parry_caster::ParryCaster;
pub use segment_caster::{CastScratch, SegmentCaster};

use rand::Rng;

/// How the rays of a scan are laid out and what a range measures.
///
/// Only [`ScanLayout::Ros`] is what this workspace's encoders and classical controllers expect:
/// they build their geometry from `n_rays` and `fov` alone, in ROS order, so they see the
/// racecar_gym layouts mirrored left ↔ right (and up to 0.6° off). Those layouts are for comparing
/// scans with racecar_gym and for running policies trained there;
/// [`LidarParams::to_ros_order`] turns such a scan into right-to-left order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanLayout {
    /// ROS `LaserScan`: `n_rays` from `−fov/2` (right) to `+fov/2` (left), both included; a range
    /// is the distance from the sensor to the first wall, clipped up to `range_min`.
    #[default]
    Ros,
    /// racecar_gym's `icra22` branch (the version racing_dreamer's experiments ran): ray `i`
    /// points at `−angle_start − i · fov / n_rays`, so ray 0 is on the car's left and the rays run
    /// clockwise, with the right end one increment short of `angle_start`. Each ray is cast from
    /// `range_min` to `range_min + range_max` along its direction, so a range is the distance to
    /// the first wall *beyond* `range_min` (nearer walls are not seen); no hit reports
    /// `range_min + range_max` before the noise and the clip to `[range_min, range_max]`.
    RacecarGym,
    /// racecar_gym's `master` branch: the rays of [`ScanLayout::RacecarGym`], cast from the sensor
    /// to `range_max`, but every range is reported `range_min` too long (it still adds `range_min`
    /// to the hit distance): walls are seen at any distance, as `distance + range_min`.
    RacecarGymMaster,
}

/// LiDAR parameters. Defaults reproduce racecar_gym's F1TENTH Hokuyo in ROS order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarParams {
    /// Number of rays. Default 1080.
    pub n_rays: usize,
    /// Field of view (rad): in the ROS layout from the first ray to the last, centred on the
    /// heading; in the racecar_gym layouts racecar_gym's `angle`, `n_rays` increments from the
    /// first ray. Default 4.712389 (270°); racecar_gym's configs write 4.71.
    pub fov: f32,
    /// Smallest reported range (m); shorter returns are clipped up to it (and in the
    /// `racecar_gym` layout the rays start there). Default 0.25.
    pub range_min: f32,
    /// Largest range (m); rays that hit nothing report it. Default 15.0.
    pub range_max: f32,
    /// Multiplicative uniform noise half-width: each range is multiplied by a factor drawn from
    /// `[1 − noise, 1 + noise]`, then clipped. Default 0.03 (racecar_gym's ±3%).
    pub noise: f32,
    /// Ray layout and range convention. Default `ros`; `racecar_gym` and `racecar_gym_master`
    /// reproduce racecar_gym's scans (see [`ScanLayout`]).
    pub layout: ScanLayout,
    /// racecar_gym's `angle_start` (rad), as written in its configs: its first ray points at
    /// `−angle_start` here (left of the heading). Its own field because racecar_gym's −2.36 is not
    /// `−fov/2` (4.71 / 2 = 2.355). Only the racecar_gym layouts read it. Default −2.36.
    pub angle_start: f32,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self {
            n_rays: 1080,
            fov: 270f32.to_radians(),
            range_min: 0.25,
            range_max: 15.0,
            noise: 0.03,
            layout: ScanLayout::Ros,
            angle_start: -2.36,
        }
    }
}

impl LidarParams {
    /// racecar_gym's F1TENTH LiDAR exactly as its `icra22` branch scans: 1080 rays, `angle_start`
    /// −2.36, `angle` 4.71, 0.25–15 m, ±3 % noise.
    pub fn racecar_gym() -> Self {
        Self {
            fov: 4.71,
            layout: ScanLayout::RacecarGym,
            ..Self::default()
        }
    }

    /// Angle of ray 0 (rad), ROS `LaserScan::angle_min`: the start angle, the smallest one only in
    /// the ROS layout (on the right); in the racecar_gym layouts `−angle_start`, on the left.
    pub fn angle_min(&self) -> f32 {
        match self.layout {
            ScanLayout::Ros => -0.5 * self.fov,
            ScanLayout::RacecarGym | ScanLayout::RacecarGymMaster => -self.angle_start,
        }
    }

    /// Angle from one ray to the next (rad), ROS `LaserScan::angle_increment`: negative
    /// (clockwise) in the racecar_gym layouts.
    pub fn angle_increment(&self) -> f32 {
        match self.layout {
            ScanLayout::Ros => self.fov / (self.n_rays.max(2) - 1) as f32,
            ScanLayout::RacecarGym | ScanLayout::RacecarGymMaster => {
                -self.fov / self.n_rays.max(1) as f32
            }
        }
    }

    /// Angle of ray `i` in the sensor frame (rad, counter-clockwise from straight ahead).
    pub fn ray_angle(&self, i: usize) -> f32 {
        match self.layout {
            // Kept in f32, operation for operation, so that ROS scans stay bit-identical.
            ScanLayout::Ros => self.angle_min() + i as f32 * self.angle_increment(),
            // In f64 like racecar_gym's numpy, rounded once.
            ScanLayout::RacecarGym | ScanLayout::RacecarGymMaster => {
                let increment = f64::from(self.fov) / self.n_rays.max(1) as f64;
                (-f64::from(self.angle_start) - i as f64 * increment) as f32
            }
        }
    }

    /// Distance from the sensor at which the rays start (m): walls nearer are not seen.
    pub fn cast_start(&self) -> f32 {
        match self.layout {
            ScanLayout::RacecarGym => self.range_min,
            ScanLayout::Ros | ScanLayout::RacecarGymMaster => 0.0,
        }
    }

    /// What an exact range adds to the distance from [`Self::cast_start`] to the hit (m):
    /// racecar_gym reports `range · hit_fraction + min_range` in both its layouts.
    pub fn range_offset(&self) -> f32 {
        match self.layout {
            ScanLayout::Ros => 0.0,
            ScanLayout::RacecarGym | ScanLayout::RacecarGymMaster => self.range_min,
        }
    }

    /// The exact range of a ray that hits nothing (m), before the noise and the clip:
    /// `range_max` (ROS) or `range_min + range_max` (racecar_gym).
    pub fn no_hit_range(&self) -> f32 {
        self.range_offset() + self.range_max
    }

    /// Reorders a scan of this layout in place so that its rays run counter-clockwise, from the
    /// right, as the ROS layout's do (ray `j` then points at `ray_angle(n_rays − 1 − j)` in the
    /// racecar_gym layouts). ROS scans are left as they are.
    pub fn to_ros_order(&self, scan: &mut [f32]) {
        if self.layout != ScanLayout::Ros {
            scan.reverse();
        }
    }

    /// Applies the multiplicative noise and the range limits to exact ranges, in place.
    pub fn apply_noise(&self, ranges: &mut [f32], rng: &mut impl Rng) {
        for r in ranges.iter_mut() {
            let factor = if self.noise > 0.0 {
                rng.random_range(1.0 - self.noise..=1.0 + self.noise)
            } else {
                1.0
            };
            *r = (*r * factor).clamp(self.range_min, self.range_max);
        }
    }
}
