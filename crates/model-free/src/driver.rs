//! A learner behind [`racing_sim::Policy`], so that the evaluation protocol, `record` and every
//! table drive it like any other driver.

use eval::{ActMode, Stochastic};
use nn::Tensor;
use racing_sim::{Action, Obs, Policy};

use crate::algorithm::Algorithm;
use crate::config::ActionParams;
use crate::obs::{ObsEncoder, RunningNorm};

/// A learner acting on single observations.
pub struct Driver<'a> {
    name: String,
    algo: &'a mut dyn Algorithm,
    encoder: ObsEncoder,
    norm: Option<RunningNorm>,
    action: ActionParams,
    mode: ActMode,
    input: Vec<f32>,
}

impl<'a> Driver<'a> {
    /// `algo` seeing scans through `encoder` (and `norm`, frozen), its actions mapped by
    /// `action`; it acts in [`ActMode::Mode`] until switched.
    pub fn new(
        name: impl Into<String>,
        algo: &'a mut dyn Algorithm,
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
}

impl Policy for Driver<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn act(&mut self, obs: &Obs) -> Action {
        // The simulator's scans always have the length and ranges its encoder was built for.
        self.encoder
            .encode(&obs.scan, &mut self.input)
            .expect("a simulator scan fits the run's encoder");
        if let Some(norm) = &self.norm {
            norm.apply(&mut self.input);
        }
        let x = Tensor::from_slice(&self.input, [1, self.input.len()]);
        let a = self.algo.act(&x, self.mode)[0];
        self.action.to_env(a)
    }
}

impl Stochastic for Driver<'_> {
    fn act_mode(&self) -> ActMode {
        self.mode
    }

    fn set_act_mode(&mut self, mode: ActMode) {
        self.mode = mode;
    }
}
