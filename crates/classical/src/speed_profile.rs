//! A speed profile along the centreline for the state-based controllers (pure pursuit, vector
//! pursuit, MPC): as fast as the lateral-acceleration limit allows in each corner, with braking
//! and acceleration limits between corners.
//!
//! Per sample: `v = min(max_speed, sqrt(lateral_accel / |κ|))`, with `|κ|` the largest curvature
//! within `curvature_window` around the sample (so the car is already slow where a corner starts);
//! then a backward pass makes every decrease reachable with `braking` and a forward pass makes every
//! increase reachable with `acceleration` (`v² ≤ v_prev² + 2 a ds`). The loop is closed, so both
//! passes run twice around it.

use racing_sim::track::Centreline;

/// Parameters of a [`SpeedProfile`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpeedProfileParams {
    /// Speed cap (m/s). Default 4.5.
    pub max_speed: f32,
    /// Lowest speed of the profile (m/s), so the car never plans to stop. Default 1.0.
    pub min_speed: f32,
    /// Lateral acceleration allowed in corners (m/s²); the tyres give ~10 (μ ≈ 1.05), the margin
    /// covers slip and tracking error. Default 5.0.
    pub lateral_accel: f32,
    /// Deceleration allowed before corners (m/s²). Default 4.0.
    pub braking: f32,
    /// Acceleration allowed out of corners (m/s²). Default 6.0.
    pub acceleration: f32,
    /// Window (m) over which the largest curvature is taken, centred on each sample. Default 1.0.
    pub curvature_window: f32,
}

impl Default for SpeedProfileParams {
    fn default() -> Self {
        Self {
            max_speed: 4.5,
            min_speed: 1.0,
            lateral_accel: 5.0,
            braking: 4.0,
            acceleration: 6.0,
            curvature_window: 1.0,
        }
    }
}

/// Target speeds at the centreline samples.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    /// Speed at each centreline sample (m/s).
    pub speeds: Vec<f32>,
    s: Vec<f32>,
    length: f32,
}

impl SpeedProfile {
    /// Builds the profile of `centreline` (see the module docs).
    pub fn new(centreline: &Centreline, p: &SpeedProfileParams) -> Self {
        let n = centreline.len();
        let s = centreline.s.clone();
        let length = centreline.length;
        if n == 0 {
            return Self {
                speeds: Vec::new(),
                s,
                length,
            };
        }
        let spacing = length / n as f32;
        let half = ((0.5 * p.curvature_window / spacing).round() as usize).min(n / 2);
        let mut v: Vec<f32> = (0..n)
            .map(|i| {
                let k = (0..=2 * half)
                    .map(|o| centreline.curvature[(i + n + o - half) % n].abs())
                    .fold(0.0f32, f32::max);
                (p.lateral_accel / k.max(1e-6))
                    .sqrt()
                    .clamp(p.min_speed, p.max_speed)
            })
            .collect();
        let ds = |i: usize| {
            let next = if i + 1 < n { s[i + 1] } else { length };
            (next - s[i]).max(0.0)
        };
        for _ in 0..2 {
            for i in (0..n).rev() {
                let j = (i + 1) % n;
                v[i] = v[i].min((v[j] * v[j] + 2.0 * p.braking * ds(i)).sqrt());
            }
        }
        for _ in 0..2 {
            for i in 0..n {
                let j = (i + 1) % n;
                v[j] = v[j].min((v[i] * v[i] + 2.0 * p.acceleration * ds(i)).sqrt());
            }
        }
        Self {
            speeds: v,
            s,
            length,
        }
    }

    /// The target speed at arc length `s` (m, wrapped), interpolated between samples.
    pub fn at(&self, s: f32) -> f32 {
        let n = self.speeds.len();
        if n == 0 {
            return 0.0;
        }
        let s = s.rem_euclid(self.length.max(f32::MIN_POSITIVE));
        let k = self.s.partition_point(|&v| v <= s).saturating_sub(1);
        let next = if k + 1 < n {
            self.s[k + 1]
        } else {
            self.length
        };
        let t = if next > self.s[k] {
            ((s - self.s[k]) / (next - self.s[k])).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.speeds[k] * (1.0 - t) + self.speeds[(k + 1) % n] * t
    }
}
