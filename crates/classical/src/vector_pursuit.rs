//! Vector pursuit (after Wit, Crane & Armstrong, "Autonomous ground vehicle path tracking",
//! J. Robotic Systems 21(8), 2004): like pure pursuit, but the path *heading* at the look-ahead
//! point is tracked too, by adding a second instantaneous screw.
//!
//! **State-based, not LiDAR-only**, like [`PurePursuit`](super::PurePursuit).
//!
//! # The formulation implemented
//!
//! In the rear-axle frame (x forward, y left), with the look-ahead point at `(x_L, y_L)`,
//! `L_d = |(x_L, y_L)|` and `α = atan2(y_L, x_L)`:
//!
//! 1. Screw `$_t` is the pure-pursuit rotation about `c_t = (0, R_t)`, `R_t = L_d² / (2 y_L)`.
//!    Following it to the look-ahead point turns the car by `2α` over the arc length
//!    `ℓ = L_d · α / sin α`.
//! 2. Screw `$_r` is a rotation about the rear axle that removes the heading error that `$_t`
//!    leaves at the look-ahead point, `φ_e = wrap(ψ_path(L) − ψ − 2α)`, `k` times more slowly.
//! 3. Both are given the time `t_L = ℓ / v` to complete: `ω_t = 2α / t_L`,
//!    `ω_r = φ_e / (k t_L)`. Screws about parallel axes add like angular velocities, so the
//!    desired screw turns at `ω_d = ω_t + ω_r` about `c_d = ω_t c_t / ω_d`, which lies on the
//!    rear-axle line (admissible for the non-holonomic car).
//!
//! The commanded curvature is therefore `κ = ω_d / v = (2α + φ_e / k) / ℓ` — the heading change
//! both screws ask for, spread over the arc — and `δ = atan(L κ)`. This form has no division by
//! `y_L`, so it stays finite on straights. `k → ∞` gives pure pursuit back; `k = 1` asks to arrive
//! with the path heading. This is a reconstruction of the method from its published description:
//! it was not checked line by line against §3 of the paper.

use std::sync::Arc;

use racing_sim::glam::Vec2;
use racing_sim::vehicle::VehicleParams;
use racing_sim::{Action, Obs, Policy, Track};

use super::path::{rear_axle, to_vehicle_frame, wrap_angle};
use super::{PurePursuit, PurePursuitParams};

/// Parameters: the pure-pursuit ones plus the orientation weight `k`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VectorPursuitParams {
    /// How lazily the heading error at the look-ahead point is corrected (`k ≥ 1`, larger =
    /// closer to pure pursuit). Default 3.0.
    pub k: f32,
    /// Look-ahead, speed profile and speed loop, as for pure pursuit.
    pub pursuit: PurePursuitParams,
}

impl Default for VectorPursuitParams {
    fn default() -> Self {
        Self {
            k: 3.0,
            pursuit: PurePursuitParams::default(),
        }
    }
}

/// Commanded curvature (1/m) of vector pursuit for a car at `origin` heading `yaw`, with the
/// look-ahead point `target` and the path heading `path_heading` there (see the module docs).
pub fn vector_pursuit_curvature(
    origin: Vec2,
    yaw: f32,
    target: Vec2,
    path_heading: f32,
    k: f32,
) -> f32 {
    let local = to_vehicle_frame(origin, yaw, target);
    let ld = local.length();
    if ld < 1e-6 {
        return 0.0;
    }
    let alpha = local.y.atan2(local.x);
    // Arc length of the pure-pursuit circle to the point; sin α/α → 1 on straights.
    let arc = if alpha.abs() < 1e-4 {
        ld
    } else {
        ld * alpha / alpha.sin()
    };
    let heading_error = wrap_angle(path_heading - yaw - 2.0 * alpha);
    (2.0 * alpha + heading_error / k.max(1e-3)) / arc
}

/// The vector-pursuit driver: a pure-pursuit driver (look-ahead point, speed loop, car) whose
/// steering also turns towards the path heading at the look-ahead point.
#[derive(Clone, Debug)]
pub struct VectorPursuit {
    params: VectorPursuitParams,
    /// Drives with `params.pursuit`.
    pursuit: PurePursuit,
}

impl VectorPursuit {
    /// A driver of the default car following `track`'s centreline.
    pub fn new(params: VectorPursuitParams, track: Arc<Track>) -> Self {
        let pursuit = PurePursuit::new(params.pursuit.clone(), track);
        Self { params, pursuit }
    }

    /// The same driver for the car `vehicle` (as [`PurePursuit::with_vehicle`]).
    pub fn with_vehicle(mut self, vehicle: &VehicleParams) -> Self {
        self.pursuit = self.pursuit.with_vehicle(vehicle);
        self
    }

    /// The parameters.
    pub fn params(&self) -> &VectorPursuitParams {
        &self.params
    }

    /// The car driven.
    pub fn vehicle(&self) -> &VehicleParams {
        self.pursuit.vehicle()
    }

    /// Wheel angle `atan(L κ)` (rad, before clipping) and the rear axle's arc length (m).
    pub fn steer(&mut self, obs: &Obs) -> (f32, f32) {
        let t = self.pursuit.target(obs);
        let vehicle = self.pursuit.vehicle();
        let rear = rear_axle(obs.pose, vehicle.lr);
        let heading = self.pursuit.path().centreline().heading_at(t.s_lookahead);
        let kappa = vector_pursuit_curvature(rear, obs.pose.yaw, t.point, heading, self.params.k);
        ((vehicle.wheelbase() * kappa).atan(), t.s)
    }
}

impl Policy for VectorPursuit {
    fn name(&self) -> &str {
        "vector_pursuit"
    }

    fn reset(&mut self) {
        self.pursuit.reset();
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let (steer, s) = self.steer(obs);
        self.pursuit.command(obs, s, steer)
    }
}

#[cfg(test)]
mod tests {
    use super::super::pursuit_curvature;
    use super::*;

    #[test]
    fn on_a_circle_it_agrees_with_pure_pursuit_and_the_radius() {
        // On the path with the path heading, the pure-pursuit arc *is* the path: no heading error.
        let r = 4.0f32;
        let origin = Vec2::new(r, 0.0);
        let yaw = std::f32::consts::FRAC_PI_2;
        for beta in [0.2f32, 0.5] {
            let target = Vec2::new(r * beta.cos(), r * beta.sin());
            let heading = yaw + beta;
            let k = vector_pursuit_curvature(origin, yaw, target, heading, 2.0);
            assert!((k - 1.0 / r).abs() < 1e-3, "{k}");
            assert!((k - pursuit_curvature(origin, yaw, target)).abs() < 1e-3);
        }
    }

    #[test]
    fn heading_term_removes_the_pure_pursuit_overshoot() {
        // On a straight path along +x, car on the line but turned 0.2 rad to the left. The pure
        // pursuit arc to (1, 0) would arrive turned 0.2 rad to the right (heading 0.2 − 2·0.2);
        // vector pursuit adds the counter-rotation, so it steers right but less hard.
        let (origin, yaw) = (Vec2::ZERO, 0.2f32);
        let target = Vec2::new(1.0, 0.0);
        let pp = pursuit_curvature(origin, yaw, target);
        let vp = vector_pursuit_curvature(origin, yaw, target, 0.0, 2.0);
        assert!(pp < vp && vp < 0.0, "{pp} {vp}");
        // k = 1 asks to arrive exactly with the path heading: heading change −0.2 over the arc.
        let vp1 = vector_pursuit_curvature(origin, yaw, target, 0.0, 1.0);
        let arc = 1.0 * 0.2 / 0.2f32.sin();
        assert!((vp1 + 0.2 / arc).abs() < 1e-4, "{vp1}");
        // And a huge k is pure pursuit.
        let vp_lazy = vector_pursuit_curvature(origin, yaw, target, 0.0, 1e6);
        assert!((vp_lazy - pp).abs() < 1e-3, "{vp_lazy} {pp}");
    }
}
