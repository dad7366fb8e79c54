//! Ray geometry of a planar scan and the clean-up every encoder applies to raw ranges.

use crate::error::{check_positive, EncodeError};

/// The F1TENTH Hokuyo UST-10LX set-up: number of rays.
pub const F1TENTH_N_RAYS: usize = 1080;
/// The F1TENTH Hokuyo UST-10LX set-up: field of view, 270° in radians.
pub const F1TENTH_FOV: f32 = 1.5 * core::f32::consts::PI;
/// The F1TENTH set-up: shortest range the sensor reports, in metres.
pub const F1TENTH_RANGE_MIN: f32 = 0.25;
/// The F1TENTH set-up: longest range the sensor reports, in metres.
pub const F1TENTH_RANGE_MAX: f32 = 15.0;

/// Where the rays of a planar scan point, in the convention of ROS `sensor_msgs/LaserScan`.
///
/// Ray `i` points at `angle_min + i * angle_increment` radians in the sensor frame, where 0 is
/// straight ahead and angles grow counter-clockwise (towards the car's left). Ray 0 is therefore
/// the car's right end of the field of view and ray `n_rays - 1` the left end.
///
/// The default is the F1TENTH Hokuyo set-up: 1080 rays over 270° (±135°), both end rays included,
/// so `angle_increment = 270° / 1079` (as ROS drivers, `f1tenth_gym` and `racecar_gym` space
/// them), `angle_min = -3π/4 ≈ -2.356` rad, ranges 0.25 m to 15 m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGeometry {
    /// Number of rays in a scan. Default 1080.
    pub n_rays: usize,
    /// Angle of ray 0, radians, counter-clockwise from straight ahead. Default `-3π/4`.
    pub angle_min: f32,
    /// Angle between neighbouring rays, radians; positive. Default `(3π/2) / 1079`.
    pub angle_increment: f32,
    /// Shortest range the sensor reports, metres. Default 0.25. Informative: shorter finite
    /// ranges are kept as they are.
    pub range_min: f32,
    /// Longest range the sensor reports, metres. Default 15. Longer ranges are clamped to it
    /// and rays with no return (NaN or ±inf) read as this range.
    pub range_max: f32,
}

impl Default for ScanGeometry {
    fn default() -> Self {
        Self::f1tenth()
    }
}

impl ScanGeometry {
    /// The F1TENTH Hokuyo set-up: 1080 rays over ±135°, 0.25 m to 15 m.
    pub fn f1tenth() -> Self {
        Self::from_fov(
            F1TENTH_N_RAYS,
            F1TENTH_FOV,
            F1TENTH_RANGE_MIN,
            F1TENTH_RANGE_MAX,
        )
    }

    /// A field of view of `fov` radians centred on straight ahead, both end rays included
    /// (`angle_increment = fov / (n_rays - 1)`).
    ///
    /// For a full 360° scan, where the end rays must not coincide, set `angle_increment` to
    /// `2π / n_rays` by hand instead.
    pub fn from_fov(n_rays: usize, fov: f32, range_min: f32, range_max: f32) -> Self {
        let angle_increment = if n_rays > 1 {
            (f64::from(fov) / (n_rays - 1) as f64) as f32
        } else {
            fov
        };
        Self {
            n_rays,
            angle_min: -0.5 * fov,
            angle_increment,
            range_min,
            range_max,
        }
    }

    /// Angle of ray `index`, radians counter-clockwise from straight ahead.
    pub fn ray_angle(&self, index: usize) -> f32 {
        (f64::from(self.angle_min) + index as f64 * f64::from(self.angle_increment)) as f32
    }

    /// Angle of the last ray, radians (the left end of the field of view).
    pub fn angle_max(&self) -> f32 {
        self.ray_angle(self.n_rays.saturating_sub(1))
    }

    /// Checks that the geometry describes at least one ray with finite angles and a positive,
    /// finite `range_max` above a non-negative `range_min`.
    pub fn validate(&self) -> Result<(), EncodeError> {
        if self.n_rays == 0 {
            return Err(EncodeError::ZeroSize {
                what: "number of rays",
            });
        }
        if !self.angle_min.is_finite() {
            return Err(EncodeError::InvalidParameter {
                name: "angle_min",
                reason: "must be finite",
            });
        }
        check_positive("angle_increment", self.angle_increment)?;
        check_positive("range_max", self.range_max)?;
        if !(self.range_min >= 0.0 && self.range_min < self.range_max) {
            return Err(EncodeError::InvalidParameter {
                name: "range_min",
                reason: "must be non-negative and below range_max",
            });
        }
        Ok(())
    }

    /// Returns [`EncodeError::ScanLength`] unless `scan` has `n_rays` ranges.
    pub fn check_scan_len(&self, scan: &[f32]) -> Result<(), EncodeError> {
        if scan.len() == self.n_rays {
            Ok(())
        } else {
            Err(EncodeError::ScanLength {
                expected: self.n_rays,
                actual: scan.len(),
            })
        }
    }

    /// Cleans one raw range: NaN and ±inf become `range_max` (and count as no return), finite
    /// ranges above `range_max` are clamped to it, negative finite ranges are an error.
    #[inline(always)]
    pub fn clean_range(
        &self,
        index: usize,
        range: f32,
        stats: &mut ScanStats,
    ) -> Result<f32, EncodeError> {
        if range.is_finite() {
            if range < 0.0 {
                return Err(EncodeError::NegativeRange {
                    index,
                    value: range,
                });
            }
            Ok(range.min(self.range_max))
        } else {
            stats.n_no_return += 1;
            Ok(self.range_max)
        }
    }

    /// Checks a raw scan in one fast pass: its length, that no finite range is negative; and
    /// counts the rays with no return. After a successful check every ray's cleaned range (see
    /// [`clean_range`](Self::clean_range)) is `min(|r|, range_max)`.
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`], or [`EncodeError::NegativeRange`] for the first negative
    /// finite range.
    pub fn check_scan(&self, scan: &[f32]) -> Result<ScanStats, EncodeError> {
        self.check_scan_len(scan)?;
        // Branch-free on the bit patterns, so that the loop vectorises.
        let (mut n_no_return, mut negative) = (0u32, 0u32);
        for &r in scan {
            let bits = r.to_bits();
            let magnitude = bits & 0x7fff_ffff;
            let non_finite = u32::from(magnitude >= 0x7f80_0000);
            n_no_return += non_finite;
            // Sign bit set, finite, and not -0.
            negative |= (bits >> 31) & (1 - non_finite) & u32::from(magnitude != 0);
        }
        if negative != 0 {
            let mut stats = ScanStats::default();
            for (index, &r) in scan.iter().enumerate() {
                self.clean_range(index, r, &mut stats)?;
            }
        }
        Ok(ScanStats {
            n_no_return: n_no_return as usize,
        })
    }

    /// The cleaned range of a ray of a scan that passed [`check_scan`](Self::check_scan).
    #[inline(always)]
    pub(crate) fn clean_checked(&self, range: f32) -> f32 {
        // NaN and ±inf become `range_max` (`f32::min` ignores NaN), -0 becomes 0.
        range.abs().min(self.range_max)
    }

    /// Writes the cleaned scan (see [`clean_range`](Self::clean_range)) into `out`.
    ///
    /// # Errors
    /// [`EncodeError::ScanLength`] or [`EncodeError::BufferLength`] for wrong lengths,
    /// [`EncodeError::NegativeRange`] for a negative range.
    pub fn clean_scan(&self, scan: &[f32], out: &mut [f32]) -> Result<ScanStats, EncodeError> {
        crate::error::check_len("cleaned scan", self.n_rays, out.len())?;
        let stats = self.check_scan(scan)?;
        for (&r, o) in scan.iter().zip(out.iter_mut()) {
            *o = self.clean_checked(r);
        }
        Ok(stats)
    }
}

/// What an encoder noticed about the scans it encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScanStats {
    /// Rays that had no return (NaN or ±inf) and were read as `range_max`.
    pub n_no_return: usize,
}

impl core::ops::Add for ScanStats {
    type Output = Self;

    fn add(self, rhs: Self) -> Self {
        Self {
            n_no_return: self.n_no_return + rhs.n_no_return,
        }
    }
}

impl core::ops::AddAssign for ScanStats {
    fn add_assign(&mut self, rhs: Self) {
        *self = *self + rhs;
    }
}
