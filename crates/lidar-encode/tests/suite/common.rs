//! Seeded random numbers and synthetic scenes shared by the tests.

use lidar_encode::ScanGeometry;

/// SplitMix64: a tiny seeded generator, enough for test data.
pub struct Rng(u64);

impl Rng {
    pub fn seed(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        let unit = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * unit
    }
}

/// A scan of uniform random ranges in `[range_min, range_max]`.
pub fn random_scan(geometry: &ScanGeometry, rng: &mut Rng) -> Vec<f32> {
    (0..geometry.n_rays)
        .map(|_| rng.uniform(geometry.range_min, geometry.range_max))
        .collect()
}

/// The scan seen from `(px, py)` heading `yaw` inside a circular room of `radius` metres
/// centred at the origin, with ray angles computed from the pose as a simulator would.
pub fn circular_room_scan(
    geometry: &ScanGeometry,
    (px, py, yaw): (f64, f64, f64),
    radius: f64,
) -> Vec<f32> {
    (0..geometry.n_rays)
        .map(|i| {
            let angle = yaw
                + f64::from(geometry.angle_min)
                + i as f64 * f64::from(geometry.angle_increment);
            let (dy, dx) = angle.sin_cos();
            // Solve |p + t d| = radius for t > 0.
            let b = px * dx + py * dy;
            let c = px * px + py * py - radius * radius;
            let t = -b + (b * b - c).sqrt();
            (t as f32).min(geometry.range_max)
        })
        .collect()
}

/// A full 360° geometry whose ray count is `n_rays`, ray 0 pointing backwards.
pub fn full_circle(n_rays: usize) -> ScanGeometry {
    ScanGeometry {
        n_rays,
        angle_min: -core::f32::consts::PI,
        angle_increment: (2.0 * core::f64::consts::PI / n_rays as f64) as f32,
        range_min: 0.25,
        range_max: 15.0,
    }
}
