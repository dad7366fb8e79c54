//! The 2D LiDAR: 1080 rays over 270°, cast against the wall segments.
//!
//! Ray order follows ROS `sensor_msgs/LaserScan`: ray `i` points at
//! `angle_min + i · angle_increment` in the sensor frame, counter-clockwise from the car's right
//! (`angle_min = −fov/2`) to its left (`+fov/2`), 0 = straight ahead; both ends are included, so
//! `angle_increment = fov / (n_rays − 1)`.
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

/// LiDAR parameters. Defaults reproduce racecar_gym's F1TENTH Hokuyo.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarParams {
    /// Number of rays. Default 1080.
    pub n_rays: usize,
    /// Field of view (rad), centred on the heading. Default 4.712389 (270°).
    pub fov: f32,
    /// Smallest reported range (m); shorter returns are clipped up to it. Default 0.25.
    pub range_min: f32,
    /// Largest range (m); rays that hit nothing report it. Default 15.0.
    pub range_max: f32,
    /// Multiplicative uniform noise half-width: each range is multiplied by a factor drawn from
    /// `[1 − noise, 1 + noise]`, then clipped. Default 0.03 (racecar_gym's ±3%).
    pub noise: f32,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self {
            n_rays: 1080,
            fov: 270f32.to_radians(),
            range_min: 0.25,
            range_max: 15.0,
            noise: 0.03,
        }
    }
}

impl LidarParams {
    /// Angle of the first ray (rad), on the car's right.
    pub fn angle_min(&self) -> f32 {
        -0.5 * self.fov
    }

    /// Angle between consecutive rays (rad).
    pub fn angle_increment(&self) -> f32 {
        self.fov / (self.n_rays.max(2) - 1) as f32
    }

    /// Angle of ray `i` in the sensor frame (rad).
    pub fn ray_angle(&self, i: usize) -> f32 {
        self.angle_min() + i as f32 * self.angle_increment()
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
