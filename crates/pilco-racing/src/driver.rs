//! The learned PILCO policy as a racing driver: centreline state → standardisation → RBF policy
//! → sine saturation into [−1, 1]² → `[motor, steering]`.

use std::sync::Arc;

use pilco::{Controller, RbfController, SineSaturation};
use racing_sim::{Action, Obs, Policy, Track};

use crate::error::Result;
use crate::state::{CentrelineState, Standardiser, STATE_DIM};

/// Actions: motor and steering.
pub const ACTION_DIM: usize = 2;

/// The saturation of both actions into [−1, 1], the simulator's action box.
pub fn action_saturation() -> SineSaturation {
    SineSaturation::new(vec![1.0; ACTION_DIM]).expect("positive bounds")
}

/// An RBF policy of `num_basis` basis functions carrying `params` (from a checkpoint).
///
/// # Errors
/// When `params` does not have the length of such a policy or is not finite.
pub fn rbf_policy(num_basis: usize, params: &[f64]) -> Result<RbfController> {
    let mut policy = RbfController::random(
        ACTION_DIM,
        num_basis,
        &[0.0; STATE_DIM],
        &[1.0; STATE_DIM],
        0,
    )?;
    policy.set_params(params)?;
    Ok(policy)
}

/// A PILCO policy driving the car.
#[derive(Clone, Debug)]
pub struct PilcoDriver {
    policy: RbfController,
    saturation: SineSaturation,
    state: CentrelineState,
    standardiser: Standardiser,
}

impl PilcoDriver {
    /// `policy` acting on the centreline state of `track` (curvature read `lookahead_m` ahead),
    /// standardised by `standardiser`.
    pub fn new(
        policy: RbfController,
        track: Arc<Track>,
        lookahead_m: f32,
        standardiser: Standardiser,
    ) -> Self {
        Self {
            policy,
            saturation: action_saturation(),
            state: CentrelineState::new(track, lookahead_m),
            standardiser,
        }
    }

    /// The saturated action at the raw centreline state `x`.
    ///
    /// # Errors
    /// Only on a dimension mismatch, which construction rules out.
    pub fn act_on_state(&self, x: &[f64]) -> Result<[f64; ACTION_DIM]> {
        let u = self.policy.act(&self.standardiser.apply(x))?;
        let u = self.saturation.apply(&u)?;
        Ok([u[0], u[1]])
    }

    /// The centreline state at `obs`.
    pub fn observe(&mut self, obs: &Obs) -> [f64; STATE_DIM] {
        self.state.extract(obs)
    }
}

impl Policy for PilcoDriver {
    fn name(&self) -> &str {
        "pilco"
    }

    fn reset(&mut self) {
        self.state.reset();
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let x = self.observe(obs);
        // The dimensions are fixed at construction, so this cannot fail; braking straight is
        // the safe answer if it ever did.
        let u = self.act_on_state(&x).unwrap_or([-1.0, 0.0]);
        [u[0] as f32, u[1] as f32]
    }
}
