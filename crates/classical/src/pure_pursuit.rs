//! Pure pursuit on the centreline (Coulter 1992): drive the circle through the rear axle that
//! reaches the look-ahead point.
//!
//! **State-based, not LiDAR-only**: it reads the pose and speed from [`Obs`] and the track's
//! centreline, which a LiDAR agent does not have.
//!
//! Per step: the rear-axle centre is the pose (centre of gravity) moved the car's `l_r` back; the
//! look-ahead distance grows with speed,
//! `L_d = clamp(lookahead_time · v + min_lookahead, ., max_lookahead)`; the look-ahead point is
//! where the centreline beyond the car's projection crosses the circle of radius `L_d`
//! (interpolated, not the nearest waypoint); in the rear-axle frame, at `(x_L, y_L)`, the circle
//! has curvature `κ = 2 y_L / L_d²` and the wheel angle is `δ = atan(L κ)`, `L` the car's
//! wheelbase. The speed follows the centreline's [`SpeedProfile`](super::SpeedProfile), read
//! `speed_lead` seconds ahead so that the speed loop brakes before corners, not in them.
//!
//! The car's wheelbase, `l_r` and steering limit come from its [`VehicleParams`]: the default car,
//! or the environment's with [`PurePursuit::with_vehicle`].

use std::sync::Arc;

use racing_sim::glam::Vec2;
use racing_sim::vehicle::VehicleParams;
use racing_sim::{Action, Obs, Policy, Track};

use super::path::{rear_axle, to_vehicle_frame, ReferencePath};
use super::{SpeedController, SpeedProfileParams};

/// Parameters (defaults tuned on the shipped tracks for the default car). The car's wheelbase,
/// `l_r` and steering limit are not parameters: they are read from its [`VehicleParams`].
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
    vehicle: VehicleParams,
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
    /// A driver of the default car following `track`'s centreline.
    pub fn new(params: PurePursuitParams, track: Arc<Track>) -> Self {
        let path = ReferencePath::new(track, &params.profile);
        Self {
            params,
            vehicle: VehicleParams::default(),
            path,
        }
    }

    /// The same driver for the car `vehicle` (its wheelbase, `l_r` and steering limit).
    pub fn with_vehicle(mut self, vehicle: &VehicleParams) -> Self {
        self.vehicle = vehicle.clone();
        self
    }

    /// The parameters.
    pub fn params(&self) -> &PurePursuitParams {
        &self.params
    }

    /// The car driven.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The reference path.
    pub fn path(&self) -> &ReferencePath {
        &self.path
    }

    /// The pursuit geometry for a car at `obs.pose` driving at `obs`'s speed.
    pub fn target(&mut self, obs: &Obs) -> PursuitTarget {
        let rear = rear_axle(obs.pose, self.vehicle.lr);
        let s = self.path.project(rear).s;
        let ld = self.params.lookahead(obs.velocity.speed());
        let (s_lookahead, point) = self.path.lookahead(rear, s, ld);
        let curvature = pursuit_curvature(rear, obs.pose.yaw, point);
        let steer = (self.vehicle.wheelbase() * curvature).atan();
        PursuitTarget {
            s,
            s_lookahead,
            point,
            curvature,
            steer,
        }
    }

    /// The action for a car at `obs` whose rear axle is at arc length `s` (m), with the wheel
    /// angle `steer` (rad, clipped to the car's limit): the speed profile read `speed_lead`
    /// seconds ahead, through the speed loop. Vector pursuit drives with it too.
    pub(super) fn command(&self, obs: &Obs, s: f32, steer: f32) -> Action {
        let p = &self.params;
        let v = obs.velocity.speed();
        let target_speed = self.path.speed_at(s + p.speed_lead * v);
        let steering = (steer / self.vehicle.max_steer).clamp(-1.0, 1.0);
        [p.speed.motor(target_speed, v), steering]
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
        self.command(obs, t.s, t.steer)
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
