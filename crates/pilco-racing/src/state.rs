//! The centreline state PILCO learns its dynamics in: a state-based reference, like the pure
//! pursuit and MPC drivers, not the LiDAR the paper's agents see. PILCO's GP and moment matching
//! are practical to about ten state dimensions, so the car is described by five numbers taken
//! from its pose and velocity relative to the centreline (`classical`' [`ReferencePath`]):
//!
//! | index | state | units |
//! |---|---|---|
//! | 0 | forward speed v_x | m/s |
//! | 1 | lateral offset from the centreline, left positive | m |
//! | 2 | heading error: car yaw − centreline heading, wrapped to (−π, π] | rad |
//! | 3 | yaw rate | rad/s |
//! | 4 | centreline curvature `state.lookahead_m` ahead of the projection | 1/m |
//!
//! PILCO does no scaling itself; [`Standardiser`] maps the state to zero mean and unit spread
//! before it reaches the GP, the policy and the cost.

use std::sync::Arc;

use classical::{wrap_angle, ReferencePath, SpeedProfileParams};
use racing_sim::{Obs, Track};

/// Dimension of the centreline state.
pub const STATE_DIM: usize = 5;
/// Index of the forward speed.
pub const SPEED: usize = 0;
/// Index of the lateral offset.
pub const LATERAL: usize = 1;
/// Index of the heading error.
pub const HEADING: usize = 2;
/// Index of the yaw rate.
pub const YAW_RATE: usize = 3;
/// Index of the curvature ahead.
pub const CURVATURE: usize = 4;

/// Turns observations into the centreline state, remembering the last projection so that each
/// step searches only near it.
#[derive(Clone, Debug)]
pub struct CentrelineState {
    path: ReferencePath,
    lookahead_m: f32,
}

impl CentrelineState {
    /// The extractor for `track`, reading the curvature `lookahead_m` ahead.
    pub fn new(track: Arc<Track>, lookahead_m: f32) -> Self {
        Self {
            path: ReferencePath::new(track, &SpeedProfileParams::default()),
            lookahead_m,
        }
    }

    /// Forgets the last projection (a new episode may start anywhere).
    pub fn reset(&mut self) {
        self.path.reset();
    }

    /// The state at `obs`.
    pub fn extract(&mut self, obs: &Obs) -> [f64; STATE_DIM] {
        let proj = self.path.project(obs.pose.position());
        let curvature = self
            .path
            .centreline()
            .curvature_at(proj.s + self.lookahead_m);
        [
            f64::from(obs.velocity.vx),
            f64::from(proj.lateral),
            f64::from(wrap_angle(obs.pose.yaw - proj.heading)),
            f64::from(obs.velocity.yaw_rate),
            f64::from(curvature),
        ]
    }
}

/// A per-state affine map to zero mean and unit standard deviation, fitted once on the random
/// episodes and frozen: the GP's data and the policy must keep one scale across iterations.
#[derive(Clone, Debug, PartialEq)]
pub struct Standardiser {
    /// Mean per state (raw units).
    pub mean: Vec<f64>,
    /// Standard deviation per state (raw units), at least the fitting floor.
    pub std: Vec<f64>,
}

impl Standardiser {
    /// The mean and standard deviation of `states`, each deviation at least `min_std`; the
    /// identity for no states.
    pub fn fit(states: &[[f64; STATE_DIM]], min_std: f64) -> Self {
        let n = states.len().max(1) as f64;
        let mut mean = vec![0.0; STATE_DIM];
        for s in states {
            for (m, v) in mean.iter_mut().zip(s) {
                *m += v / n;
            }
        }
        let mut var = [0.0; STATE_DIM];
        for s in states {
            for ((w, v), m) in var.iter_mut().zip(s).zip(&mean) {
                *w += (v - m) * (v - m) / n;
            }
        }
        let std = var.iter().map(|v| v.sqrt().max(min_std)).collect();
        Self { mean, std }
    }

    /// `x` standardised.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.mean)
            .zip(&self.std)
            .map(|((v, m), s)| (v - m) / s)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use racing_sim::{Pose, Track};

    fn obs_at(pose: Pose, vx: f32, yaw_rate: f32) -> Obs {
        let mut obs = Obs {
            pose,
            ..Obs::default()
        };
        obs.velocity.vx = vx;
        obs.velocity.yaw_rate = yaw_rate;
        obs
    }

    /// On the ring (centreline radius 5 m, driven counter-clockwise) the state of a known pose
    /// is known in closed form: at (5.3, 0) the car is 0.3 m outside, i.e. to the right of the
    /// centreline, which heads +y there; a car yawed 0.2 rad left of +y has heading error 0.2.
    #[test]
    fn the_state_of_a_known_pose_on_the_ring() {
        let track = Arc::new(Track::ring(3.8, 6.2, 0.05).unwrap());
        let mut state = CentrelineState::new(track, 1.0);
        let yaw = std::f32::consts::FRAC_PI_2 + 0.2;
        let x = state.extract(&obs_at(Pose::new(5.3, 0.0, yaw), 1.5, 0.4));
        assert!((x[SPEED] - 1.5).abs() < 1e-6, "{x:?}");
        assert!((x[LATERAL] + 0.3).abs() < 0.01, "lateral {}", x[LATERAL]);
        assert!(
            (x[HEADING] - 0.2).abs() < 0.01,
            "heading error {}",
            x[HEADING]
        );
        assert!((x[YAW_RATE] - 0.4).abs() < 1e-6, "{x:?}");
        assert!(
            (x[CURVATURE] - 0.2).abs() < 0.01,
            "curvature {}",
            x[CURVATURE]
        );
        // A quarter turn on, inside the centreline, heading 0.3 rad to its right.
        state.reset();
        let yaw = std::f32::consts::PI - 0.3;
        let x = state.extract(&obs_at(Pose::new(0.0, 4.6, yaw), 0.0, 0.0));
        assert!((x[LATERAL] - 0.4).abs() < 0.01, "lateral {}", x[LATERAL]);
        assert!(
            (x[HEADING] + 0.3).abs() < 0.01,
            "heading error {}",
            x[HEADING]
        );
    }

    #[test]
    fn standardised_states_have_zero_mean_and_unit_spread() {
        let states = [[1.0, 0.1, 0.0, 0.0, 0.2], [3.0, -0.1, 0.2, 1.0, 0.2]];
        let s = Standardiser::fit(&states, 0.05);
        assert_eq!(s.mean, vec![2.0, 0.0, 0.1, 0.5, 0.2]);
        assert_eq!(s.std[4], 0.05, "a constant state gets the floor");
        let a = s.apply(&states[0]);
        assert!(
            (a[0] + 1.0).abs() < 1e-12 && (a[1] - 1.0).abs() < 1e-12,
            "{a:?}"
        );
    }
}
