//! Acting in the world: the recurrent state carried between scans, the evaluation actions and
//! exploration noise.

use eval::{ActMode, Stochastic};
use racing_sim::{Action, Obs, Policy};
use rand::Rng;

use nn::{Tape, Tensor};

use super::{Acting, Agent};
use crate::{AgentError, EvalAction};

impl Agent {
    /// An actor-space action (`[-1, 1]²`) as the simulator's `[motor, steering]`: the motor is
    /// mapped linearly onto `model.motor_range`.
    pub fn to_env(&self, a: [f32; 2]) -> Action {
        let [lo, hi] = self.config.model.motor_range;
        [lo + (a[0].clamp(-1.0, 1.0) + 1.0) * 0.5 * (hi - lo), a[1]]
    }

    /// The inverse of [`Agent::to_env`], clamped to `[-1, 1]` (a motor outside the range maps to
    /// its nearest end): how another driver's action (the prefill's) enters the replay.
    pub fn to_actor(&self, env: Action) -> [f32; 2] {
        let [lo, hi] = self.config.model.motor_range;
        [
            (2.0 * (env[0] - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0),
            env[1].clamp(-1.0, 1.0),
        ]
    }

    /// The actor-space action of the latest [`Agent::try_act`] (what the replay stores).
    pub fn last_action(&self) -> [f32; 2] {
        self.acting.prev_action
    }

    /// The next action for `scan` (ranges in metres, in the run's LiDAR layout; for the
    /// simulator, see [`Agent::to_env`]), updating the recurrent state (posterior filtering).
    ///
    /// # Errors
    /// [`AgentError::Obs`] for a scan of the wrong length.
    pub fn try_act(&mut self, scan: &[f32]) -> Result<Action, AgentError> {
        let Acting {
            latent,
            prev_action,
            mode,
            eval_action,
            rng,
            input,
        } = &mut self.acting;
        self.codec.input(scan, input)?;
        let wm = &self.world_model;
        let tape = Tape::inference(&self.store);
        let prev = match latent.take() {
            Some((d, s)) => wm.rssm.state_from(&tape, d, s),
            None => wm.rssm.initial(&tape, 1),
        };
        let embed = wm
            .encoder
            .forward(tape.constant(Tensor::from_slice(input, [1, input.len()])));
        let action_in = tape.constant(Tensor::from_slice(prev_action, [1, 2]));
        let (mut post, _) = wm.rssm.obs_step(&prev, action_in, embed, rng);
        let how = match *mode {
            ActMode::Sample => None,
            ActMode::Mode => Some(*eval_action),
        };
        if how.is_some_and(EvalAction::mean_latent) {
            // Filtering with the most likely latent: the Gaussian mean, or each categorical's
            // most likely class.
            post.stoch = post.dist.mode();
        }
        let dist = self.behavior.actor.dist(post.feature());
        let action = match how {
            Some(a) if a.best_of_100() => dist.best_of(&Tensor::randn([100, 2], 1.0, rng)),
            Some(_) => dist.mode().value(),
            None => {
                let noise = Tensor::randn([1, 2], 1.0, rng);
                dist.rsample(&noise).action.value()
            }
        };
        let mut a = [action.data()[0], action.data()[1]];
        if *mode == ActMode::Sample {
            a = explore(a, self.config.train.expl_noise, rng);
        }
        *latent = Some((post.deter.value(), post.stoch.value()));
        *prev_action = a;
        Ok(self.to_env(a))
    }
}

/// DreamerV1's evaluation action: of the tanh-Normal samples `tanh(μ + σ·ε_k)` (one per row of
/// `noise`), the one of highest density `ln N(u; μ, σ) − Σ_d ln(1 − tanh² u_d)`, as a `[1, d]`
/// tensor. `mean` and `std` are one row of `d` values.
///
/// The density is [`nn::dist::TanhNormal::log_prob_pre_tanh`]'s, written out on plain floats
/// for one row: the argmax over 100 samples is sensitive to the last bit, and the committed
/// evaluations were made with this form (the tape's vectorised softplus rounds differently).
pub fn best_of_samples(mean: &[f32], std: &[f32], noise: &[f32]) -> Tensor {
    let d = mean.len();
    let softplus = |x: f32| x.max(0.0) + (-x.abs()).exp().ln_1p();
    let mut best = (f32::NEG_INFINITY, 0);
    for (k, eps) in noise.chunks_exact(d).enumerate() {
        let mut lp = 0.0;
        for i in 0..d {
            let u = mean[i] + std[i] * eps[i];
            // ln(1 − tanh² u) = 2(ln 2 − u − softplus(−2u)), stable for large |u|.
            let log_det = 2.0 * (std::f32::consts::LN_2 - u - softplus(-2.0 * u));
            lp += -0.5 * eps[i] * eps[i] - std[i].ln() - log_det;
        }
        if lp > best.0 {
            best = (lp, k);
        }
    }
    let eps = &noise[best.1 * d..(best.1 + 1) * d];
    let a: Vec<f32> = (0..d).map(|i| (mean[i] + std[i] * eps[i]).tanh()).collect();
    Tensor::from_vec(a, [1, d])
}

/// `a` plus N(0, `sd`²) exploration noise on each component, clipped to `[-1, 1]`.
pub fn explore(mut a: [f32; 2], sd: f32, rng: &mut impl Rng) -> [f32; 2] {
    for v in &mut a {
        *v = (*v + sd * nn::standard_normal(rng)).clamp(-1.0, 1.0);
    }
    a
}

impl Policy for Agent {
    fn name(&self) -> &str {
        "dreamer"
    }

    fn reset(&mut self) {
        self.acting.latent = None;
        self.acting.prev_action = [0.0; 2];
    }

    /// As [`Agent::try_act`]; a scan the codec refuses (never one from the simulator) brakes.
    fn act(&mut self, obs: &Obs) -> Action {
        self.try_act(&obs.scan).unwrap_or([-1.0, 0.0])
    }
}

impl Stochastic for Agent {
    fn act_mode(&self) -> ActMode {
        self.acting.mode
    }

    fn set_act_mode(&mut self, mode: ActMode) {
        self.acting.mode = mode;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// One action of a fresh `debug` agent in evaluation `mode` on a fixed scan, with the
    /// acting generator at `seed`: the action and the latent it leaves.
    fn first_step(mode: EvalAction, seed: u64) -> (Action, Vec<f32>) {
        let config = crate::DreamerConfig::load("debug", &[]).unwrap();
        let track = std::sync::Arc::new(racing_sim::Track::load("austria").unwrap());
        let mut agent = Agent::new(&config, track, 0).unwrap();
        agent.set_act_mode(ActMode::Mode);
        agent.set_eval_action(mode);
        agent.acting.rng = ChaCha8Rng::seed_from_u64(seed);
        let scan: Vec<f32> = (0..config.env.lidar.n_rays)
            .map(|i| 1.0 + (i as f32 * 0.01).sin().abs() * 5.0)
            .collect();
        let action = agent.try_act(&scan).unwrap();
        let (_, stoch) = agent.acting.latent.clone().unwrap();
        (action, stoch.data().to_vec())
    }

    #[test]
    fn the_crossed_modes_take_each_half_from_their_parents() {
        use EvalAction::*;
        for a in EvalAction::ALL {
            assert_eq!(EvalAction::from_name(a.name()), Some(a));
        }
        assert_eq!(EvalAction::from_name("median"), None);
        // The latent: the posterior mean for Mean and BestOf100MeanLatent whatever the
        // generator, a sample for the other two, the same sample for the same generator.
        let (mean, mean_latent) = first_step(Mean, 1);
        assert_eq!(first_step(BestOf100MeanLatent, 2).1, mean_latent);
        assert_eq!(first_step(Mean, 2), (mean, mean_latent.clone()));
        let (_, sampled) = first_step(BestOf100, 1);
        assert_ne!(sampled, mean_latent);
        assert_eq!(first_step(MeanSampledLatent, 1).1, sampled);
        assert_ne!(first_step(MeanSampledLatent, 2).1, sampled);
        // The action: tanh of the mean is a function of the latent alone; the best of 100
        // samples also of the generator.
        assert_ne!(first_step(BestOf100MeanLatent, 1).0, mean);
    }

    #[test]
    fn best_of_samples_weighs_the_change_of_variables() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let noise = Tensor::randn([100, 2], 1.0, &mut rng);
        // A narrow Gaussian: the best sample is near tanh(μ).
        let a = best_of_samples(&[0.5, -1.0], &[0.05, 0.05], noise.data());
        assert!((a.data()[0] - 0.5f32.tanh()).abs() < 0.02, "{:?}", a.data());
        assert!(
            (a.data()[1] - (-1.0f32).tanh()).abs() < 0.02,
            "{:?}",
            a.data()
        );
        // A wide one: the squashed density piles up at ±1, so the most likely action is extreme
        // (without the Jacobian it would be the sample nearest μ = 0).
        let a = best_of_samples(&[0.0, 0.0], &[3.0, 3.0], noise.data());
        assert!(a.data().iter().all(|v| v.abs() > 0.9), "{:?}", a.data());
    }
}
