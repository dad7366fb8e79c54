//! Pure pursuit on the centreline (Coulter 1992): drive the circle through the rear axle that
//! reaches the look-ahead point.
//!
//! **State-based, not LiDAR-only**: it reads the pose and speed from [`Obs`] and the track's
//! centreline, which a LiDAR agent does not have.
//!
//! Per step: the rear-axle centre is the pose (centre of gravity) moved `lr` back; the look-ahead
//! distance grows with speed, `L_d = clamp(lookahead_time · v + min_lookahead, ., max_lookahead)`;
//! the look-ahead point is where the centreline beyond the car's projection crosses the circle of
//! radius `L_d` (interpolated, not the nearest waypoint); in the rear-axle frame, at `(x_L, y_L)`,
//! the circle has curvature `κ = 2 y_L / L_d²` and the wheel angle is `δ = atan(L κ)`. The speed
//! follows the centreline's [`SpeedProfile`](super::SpeedProfile), read `speed_lead` seconds ahead
//! so that the speed loop brakes before corners, not in them.

use std::sync::Arc;

use racing_sim::glam::Vec2;
use racing_sim::{Action, Obs, Policy, Track};

use super::path::{rear_axle, to_vehicle_frame, ReferencePath};
use super::{SpeedController, SpeedProfileParams};

/// Parameters (defaults tuned on the shipped tracks for the 0.33 m wheelbase car).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PurePursuitParams {
    /// Look-ahead growth with speed (s: metres per m/s). Default 0.2.
    pub lookahead_time: f32,
    /// Look-ahead at standstill (m). Default 0.4: Treitlstrasse's hairpins (radius ~0.8 m) are
    /// cut into the wall with 0.6.
    pub min_lookahead: f32,
    /// Longest look-ahead (m). Default 2.0.
    pub max_lookahead: f32,
    /// Wheelbase L (m). Default 0.3302 (l_f + l_r of the simulated car).
    pub wheelbase: f32,
    /// Distance from the centre of gravity back to the rear axle l_r (m). Default 0.17145.
    pub lr: f32,
    /// Maximum steering angle (rad). Default 0.4189.
    pub max_steer: f32,
    /// How far ahead (s, at the current speed) the speed profile is read. Default 0.3.
    pub speed_lead: f32,
    /// The speed profile along the centreline.
    pub profile: SpeedProfileParams,
    /// The speed loop.
    pub speed: SpeedController,
}

impl Default for PurePursuitParams {
    fn default() -> Self {
        Self {
            lookahead_time: 0.2,
            min_lookahead: 0.4,
            max_lookahead: 2.0,
            wheelbase: 0.3302,
            lr: 0.17145,
            max_steer: 0.4189,
            speed_lead: 0.3,
            profile: SpeedProfileParams::default(),
            speed: SpeedController::default(),
        }
    }
}

impl PurePursuitParams {
    /// The look-ahead distance (m) at speed `v` (m/s).
    pub fn lookahead(&self, v: f32) -> f32 {
        (self.lookahead_time * v.max(0.0) + self.min_lookahead).min(self.max_lookahead)
    }
}

/// Curvature (1/m, positive = left) of the circle that starts at `origin` with heading `yaw` and
/// passes through `target`: `2 y_L / L_d²` in the vehicle frame.
pub fn pursuit_curvature(origin: Vec2, yaw: f32, target: Vec2) -> f32 {
    let local = to_vehicle_frame(origin, yaw, target);
    let d2 = local.length_squared();
    if d2 > 1e-9 {
        2.0 * local.y / d2
    } else {
        0.0
    }
}

/// The pure-pursuit driver.
#[derive(Clone, Debug)]
pub struct PurePursuit {
    params: PurePursuitParams,
    path: ReferencePath,
}

/// The geometry of one pursuit step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PursuitTarget {
    /// Arc length of the rear axle's projection (m).
    pub s: f32,
    /// Arc length of the look-ahead point (m).
    pub s_lookahead: f32,
    /// The look-ahead point (map frame, m).
    pub point: Vec2,
    /// Commanded path curvature (1/m).
    pub curvature: f32,
    /// Wheel angle `atan(L κ)` before clipping (rad).
    pub steer: f32,
}

impl PurePursuit {
    /// A driver following `track`'s centreline.
    pub fn new(params: PurePursuitParams, track: Arc<Track>) -> Self {
        let path = ReferencePath::new(track, &params.profile);
        Self { params, path }
    }

    /// The parameters.
    pub fn params(&self) -> &PurePursuitParams {
        &self.params
    }

    /// The reference path.
    pub fn path(&self) -> &ReferencePath {
        &self.path
    }

    /// The pursuit geometry for a car at `obs.pose` driving at `obs`'s speed.
    pub fn target(&mut self, obs: &Obs) -> PursuitTarget {
        let p = &self.params;
        let rear = rear_axle(obs.pose, p.lr);
        let s = self.path.project(rear).s;
        let ld = p.lookahead(obs.velocity.speed());
        let (s_lookahead, point) = self.path.lookahead(rear, s, ld);
        let curvature = pursuit_curvature(rear, obs.pose.yaw, point);
        let steer = (p.wheelbase * curvature).atan();
        PursuitTarget {
            s,
            s_lookahead,
            point,
            curvature,
            steer,
        }
    }
}

impl Policy for PurePursuit {
    fn name(&self) -> &str {
        "pure_pursuit"
    }

    fn reset(&mut self) {
        self.path.reset();
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let t = self.target(obs);
        let p = &self.params;
        let v = obs.velocity.speed();
        let target_speed = self.path.speed_at(t.s + p.speed_lead * v);
        let steering = (t.steer / p.max_steer).clamp(-1.0, 1.0);
        [p.speed.motor(target_speed, v), steering]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_of_a_point_on_a_circle_is_its_inverse_radius() {
        // A car on a circle of radius 3 about the origin, at (3, 0) heading +y (counter-clockwise).
        let r = 3.0f32;
        for beta in [0.1f32, 0.3, 0.8] {
            let target = Vec2::new(r * beta.cos(), r * beta.sin());
            let k = pursuit_curvature(Vec2::new(r, 0.0), std::f32::consts::FRAC_PI_2, target);
            assert!((k - 1.0 / r).abs() < 1e-4, "{beta}: {k}");
        }
        // Clockwise: negative curvature.
        let k = pursuit_curvature(
            Vec2::new(r, 0.0),
            -std::f32::consts::FRAC_PI_2,
            Vec2::new(r * 0.9f32.cos(), -r * 0.9f32.sin()),
        );
        assert!((k + 1.0 / r).abs() < 1e-4, "{k}");
    }

    #[test]
    fn lookahead_grows_with_speed_and_saturates() {
        let p = PurePursuitParams::default();
        assert_eq!(p.lookahead(0.0), p.min_lookahead);
        assert!(p.lookahead(2.0) > p.lookahead(1.0));
        assert_eq!(p.lookahead(100.0), p.max_lookahead);
    }
}
