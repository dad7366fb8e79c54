//! A learner behind [`racing_sim::Policy`], so that the evaluation protocol, `record` and every
//! table drive it like any other driver.

use std::borrow::BorrowMut;

use eval::{ActMode, Stochastic};
use nn::Tensor;
use racing_sim::{Action, Obs, Policy};

use crate::algorithm::Algorithm;
use crate::config::ActionParams;
use crate::obs::{ObsEncoder, RunningNorm};
use crate::MfError;

/// A learner acting on single observations. `A` is how the driver holds the learner: borrowed
/// (`&mut dyn Algorithm`, an evaluation during training) or owned (`Box<dyn Algorithm>`, a
/// loaded policy that outlives its loader, as in the Python package).
pub struct Driver<A> {
    name: String,
    algo: A,
    encoder: ObsEncoder,
    norm: Option<RunningNorm>,
    action: ActionParams,
    mode: ActMode,
    input: Vec<f32>,
}

impl<A: BorrowMut<dyn Algorithm>> Driver<A> {
    /// `algo` seeing scans through `encoder` (and `norm`, frozen), its actions mapped by
    /// `action`; it acts in [`ActMode::Mode`] until switched.
    pub fn new(
        name: impl Into<String>,
        algo: A,
        encoder: ObsEncoder,
        norm: Option<RunningNorm>,
        action: ActionParams,
    ) -> Self {
        let d = encoder.dim();
        Self {
            name: name.into(),
            algo,
            encoder,
            norm,
            action,
            mode: ActMode::Mode,
            input: vec![0.0; d],
        }
    }

    /// The action for `scan` (ranges in metres, in the run's LiDAR layout).
    ///
    /// # Errors
    /// [`MfError::Obs`] for a scan of another length than the run's LiDAR.
    pub fn try_act(&mut self, scan: &[f32]) -> Result<Action, MfError> {
        self.encoder.encode(scan, &mut self.input)?;
        if let Some(norm) = &self.norm {
            norm.apply(&mut self.input);
        }
        let x = Tensor::from_slice(&self.input, [1, self.input.len()]);
        let a = self.algo.borrow_mut().act(&x, self.mode)[0];
        Ok(self.action.to_env(a))
    }
}

impl<A: BorrowMut<dyn Algorithm>> Policy for Driver<A> {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, obs: &Obs) -> Action {
        // The simulator's scans always have the length and ranges its encoder was built for.
        self.try_act(&obs.scan)
            .expect("a simulator scan fits the run's encoder")
    }
}

impl<A: BorrowMut<dyn Algorithm>> Stochastic for Driver<A> {
    fn act_mode(&self) -> ActMode {
        self.mode
    }

    fn set_act_mode(&mut self, mode: ActMode) {
        self.mode = mode;
    }
}
