//! The agent: parameters, the three optimisers, one training step, and acting in the world.

use std::collections::BTreeMap;
use std::sync::Arc;

use eval::{ActMode, Stochastic};
use nn::optim::{clip_grad_norm, Adam, AdamConfig};
use nn::{ParamId, ParamStore, Tape, Tensor};
use racing_sim::{Action, Obs, Policy, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::behavior::Behavior;
use crate::obs::ObsCodec;
use crate::replay::Replay;
use crate::world_model::{Batch, WorldModel};
use crate::{AgentError, DreamerConfig, EvalAction};

/// Named scalar losses of one training step (`model`, `image`, `reward`, `pcont`, `div`,
/// `actor`, `value`, `return`, and the three gradient norms before clipping).
pub type Losses = BTreeMap<String, f32>;

/// A Dreamer agent.
pub struct Agent {
    /// Its settings.
    pub config: DreamerConfig,
    /// Every parameter.
    pub store: ParamStore,
    /// Encoder, RSSM, decoder, reward and discount heads.
    pub world_model: WorldModel,
    /// Actor and value.
    pub behavior: Behavior,
    /// The world model's Adam.
    pub model_opt: Adam,
    /// The actor's Adam.
    pub actor_opt: Adam,
    /// The value's Adam.
    pub value_opt: Adam,
    /// Time every op of the next training steps (see [`Agent::profile`]).
    pub profiling: bool,
    profile: BTreeMap<&'static str, nn::OpTime>,
    codec: ObsCodec,
    ids: [Vec<ParamId>; 3],
    acting: Acting,
}

/// The recurrent state carried between `act` calls.
struct Acting {
    latent: Option<(Tensor, Tensor)>,
    prev_action: Action,
    mode: ActMode,
    eval_action: EvalAction,
    rng: ChaCha8Rng,
    input: Vec<f32>,
}

impl Agent {
    /// A freshly initialised agent for `track`, its weights drawn from `seed`. Sets `nn`'s
    /// process-wide compute mode from `train.compute`.
    ///
    /// # Errors
    /// [`AgentError::Config`] or [`AgentError::Obs`] for an unusable config.
    pub fn new(config: &DreamerConfig, track: Arc<Track>, seed: u64) -> Result<Self, AgentError> {
        config.validate()?;
        // The products' arithmetic is process-wide in nn; the agent's config decides it.
        nn::set_compute(config.train.compute.resolve());
        let codec = ObsCodec::new(
            config.model.obs,
            &config.env,
            track,
            config.model.image_size,
        )?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let world_model = WorldModel::new(
            config,
            codec.input_frame(),
            codec.target_frame(),
            &mut store,
            &mut rng,
        );
        let model_ids = store.ids();
        let behavior = Behavior::new(config, world_model.feature_dim(), &mut store, &mut rng);
        let actor_ids = store.ids_with_prefix("actor/");
        let value_ids = store.ids_with_prefix("value/");
        let t = &config.train;
        let adam = |ids: &[ParamId], lr: f32, eps: f32| {
            Adam::new(
                ids.to_vec(),
                AdamConfig {
                    lr,
                    eps,
                    ..AdamConfig::default()
                },
            )
        };
        let acting = Acting {
            latent: None,
            prev_action: [0.0; 2],
            mode: ActMode::Sample,
            eval_action: config.schedule.eval_actions[0],
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_0ac7),
            input: vec![0.0; codec.input_frame().len()],
        };
        Ok(Agent {
            model_opt: adam(
                &model_ids,
                t.model_lr,
                t.model_adam_eps.unwrap_or(t.adam_eps),
            ),
            actor_opt: adam(&actor_ids, t.actor_lr, t.adam_eps),
            value_opt: adam(&value_ids, t.value_lr, t.adam_eps),
            config: config.clone(),
            store,
            world_model,
            behavior,
            codec,
            ids: [model_ids, actor_ids, value_ids],
            acting,
            profiling: false,
            profile: BTreeMap::new(),
        })
    }

    /// Per-op times summed over the training steps run with [`Agent::profiling`] on.
    pub fn profile(&self) -> &BTreeMap<&'static str, nn::OpTime> {
        &self.profile
    }

    /// The observation codec.
    pub fn codec(&self) -> &ObsCodec {
        &self.codec
    }

    /// Parameter counts: `(world model, actor, value)`.
    pub fn param_counts(&self) -> [usize; 3] {
        self.ids
            .clone()
            .map(|ids| ids.iter().map(|&id| self.store.get(id).numel()).sum())
    }

    /// How [`ActMode::Mode`] acts (evaluation): see [`EvalAction`].
    pub fn set_eval_action(&mut self, action: EvalAction) {
        self.acting.eval_action = action;
    }

    /// The acting generator's position (for checkpoints).
    pub fn acting_rng(&self) -> &ChaCha8Rng {
        &self.acting.rng
    }

    /// Restores the acting generator.
    pub fn set_acting_rng(&mut self, rng: ChaCha8Rng) {
        self.acting.rng = rng;
    }

    /// A batch of `train.batch` sequences of `train.length` steps from `replay`, drawn as
    /// `train.sampling` says, rewards scaled by `train.reward_scale`.
    ///
    /// # Errors
    /// [`AgentError::Replay`] when the replay has no episode that can be drawn.
    pub fn sample_batch(&self, replay: &Replay, rng: &mut impl Rng) -> Result<Batch, AgentError> {
        let t = &self.config.train;
        let (b, t_len) = (t.batch, t.length);
        let seqs = replay.sample(b, t_len, t.sampling, rng)?;
        let (li, lt) = (
            self.codec.input_frame().len(),
            self.codec.target_frame().len(),
        );
        let n_rays = replay.n_rays();
        let rows = t_len * b;
        let (mut input, mut target) = (vec![0.0; rows * li], vec![0.0; rows * lt]);
        let (mut actions, mut rewards, mut discounts) =
            (vec![0.0; rows * 2], vec![0.0; rows], vec![0.0; rows]);
        let (mut absorbing, mut returns_to_go) = (vec![false; rows], vec![0.0; rows]);
        let mut scan = vec![0.0; n_rays];
        for (j, s) in seqs.iter().enumerate() {
            let e = &replay.episodes()[s.episode];
            let to_go = e.returns_to_go(t.gamma);
            for step in 0..t_len {
                let row = step * b + j;
                let (k, past_end) = e.step_or_absorbing(s.start + step);
                e.scan(k, n_rays, &mut scan);
                self.codec
                    .input(&scan, &mut input[row * li..(row + 1) * li])?;
                self.codec
                    .target(&scan, e.pose(k), &mut target[row * lt..(row + 1) * lt])?;
                absorbing[row] = past_end;
                if !past_end {
                    actions[row * 2..row * 2 + 2].copy_from_slice(&e.actions[k]);
                    rewards[row] = e.rewards[k] * t.reward_scale;
                    discounts[row] = e.discounts[k];
                    returns_to_go[row] = to_go[k];
                }
            }
        }
        Ok(Batch {
            length: t_len,
            batch: b,
            input: Tensor::from_vec(input, [rows, li]),
            target: Tensor::from_vec(target, [rows, lt]),
            actions: Tensor::from_vec(actions, [t_len, b, 2]),
            rewards: Tensor::from_vec(rewards, [rows, 1]),
            discounts: Tensor::from_vec(discounts, [rows, 1]),
            absorbing,
            returns_to_go,
        })
    }

    /// One update of world model, actor and value on `batch`, each from its own loss with the
    /// pre-update weights (as DreamerV1), each clipped to `train.grad_clip` (the world model's to
    /// `train.model_grad_clip` where set). With
    /// `learn_behavior` false only the world model learns (no imagination is run): the
    /// `train.behavior_warmup` updates.
    ///
    /// # Errors
    /// [`AgentError::Diverged`], naming the module and the loss term, gradient or parameter:
    /// when a loss or a gradient norm is not finite (the weights are then left untouched), or
    /// when a parameter is not finite after the update.
    pub fn train_step(
        &mut self,
        batch: &Batch,
        learn_behavior: bool,
        rng: &mut impl Rng,
    ) -> Result<Losses, AgentError> {
        let clip = self.config.train.grad_clip;
        let model_clip = self.config.train.model_grad_clip.unwrap_or(clip);
        let mut losses = Losses::new();
        let [model_ids, actor_ids, value_ids] = &self.ids;
        let mut return_scale = None;
        let (mut g_model, mut g_behavior) = {
            let tape = Tape::new(&self.store);
            tape.set_profiling(self.profiling);
            let model = self.world_model.loss(&tape, batch, rng);
            let behavior = learn_behavior.then(|| {
                let start = model.observed.flatten();
                self.behavior
                    .loss(&self.world_model, &start, &batch.live_rows(), rng)
            });
            losses.insert("model".into(), model.loss.item());
            for (name, v) in &model.terms {
                losses.insert((*name).into(), v.item());
            }
            if let Some(b) = &behavior {
                losses.insert("actor".into(), b.actor.item());
                losses.insert("value".into(), b.value.item());
                losses.insert("return".into(), b.mean_return);
                losses.insert("actor_entropy".into(), b.entropy);
                if let Some(s) = b.return_scale {
                    losses.insert("return_scale".into(), s.scale);
                    return_scale = Some(s);
                }
            }
            // The most specific term: the total `model` only when no term of it is named.
            let bad = losses
                .iter()
                .filter(|(_, v)| !v.is_finite())
                .min_by_key(|(name, _)| name.as_str() == "model");
            if let Some((name, v)) = bad {
                return Err(AgentError::Diverged(format!(
                    "loss term `{name}` of the {} is {v}",
                    module_of_loss(name)
                )));
            }
            let scale = self.config.train.reward_scale;
            losses.extend(crate::diagnostics::diagnostics(
                batch,
                &model,
                behavior.as_ref(),
                scale,
            ));
            // Each loss only for its own parameters: the actor's gradient flows through the
            // dynamics and the heads without computing their weight gradients.
            let (g_model, g_behavior) = match &behavior {
                Some(b) => {
                    let g_model = tape.backward_retain_for(model.loss, model_ids)?;
                    let g_actor = tape.backward_retain_for(b.actor, actor_ids)?;
                    let g_value = tape.backward_for(b.value, value_ids)?;
                    (g_model, Some((g_actor, g_value)))
                }
                None => (tape.backward_for(model.loss, model_ids)?, None),
            };
            if self.profiling {
                for (op, t) in tape.profile() {
                    let e = self.profile.entry(op).or_default();
                    e.calls += t.calls;
                    e.forward_s += t.forward_s;
                    e.backward_s += t.backward_s;
                }
            }
            (g_model, g_behavior)
        };
        let mut norms = vec![(
            "model_grad_norm",
            "world model",
            clip_grad_norm(&mut g_model, model_ids, model_clip),
        )];
        if let Some((g_actor, g_value)) = &mut g_behavior {
            let actor = clip_grad_norm(g_actor, actor_ids, clip);
            let value = clip_grad_norm(g_value, value_ids, clip);
            norms.push(("actor_grad_norm", "actor", actor));
            norms.push(("value_grad_norm", "value", value));
        }
        for (name, module, n) in norms {
            if !n.is_finite() {
                return Err(AgentError::Diverged(format!(
                    "the gradient norm of the {module} ({name}) is {n}"
                )));
            }
            losses.insert(name.into(), n);
        }
        self.model_opt.step(&mut self.store, &g_model);
        self.check_finite(model_ids, "world model")?;
        if let Some((g_actor, g_value)) = &g_behavior {
            self.actor_opt.step(&mut self.store, g_actor);
            self.value_opt.step(&mut self.store, g_value);
            if let Some(slow) = &self.behavior.slow {
                let updates = self.value_opt.step_count(value_ids[0]);
                slow.after_update(updates, &mut self.store);
            }
            self.check_finite(actor_ids, "actor")?;
            self.check_finite(value_ids, "value")?;
        }
        if let (Some(norm), Some(step)) = (&self.behavior.return_norm, return_scale) {
            norm.commit(&mut self.store, step);
        }
        Ok(losses)
    }

    /// [`AgentError::Diverged`] naming the first parameter of `ids` that holds a non-finite
    /// value (an optimiser step can overflow even from finite gradients).
    fn check_finite(&self, ids: &[ParamId], module: &str) -> Result<(), AgentError> {
        for &id in ids {
            if let Some(v) = self.store.get(id).data().iter().find(|v| !v.is_finite()) {
                return Err(AgentError::Diverged(format!(
                    "parameter `{}` of the {module} is {v} after the update",
                    self.store.name(id)
                )));
            }
        }
        Ok(())
    }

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
        if how == Some(EvalAction::Mean) {
            // Filtering with the most likely latent: the Gaussian mean, or each categorical's
            // most likely class.
            post.stoch = post.dist.mode();
        }
        let dist = self.behavior.actor.dist(post.feature());
        let action = match how {
            Some(EvalAction::Mean) => dist.mode().value(),
            Some(EvalAction::BestOf100) => {
                let (mu, sd) = (dist.base.mean.value(), dist.base.std.value());
                let noise = Tensor::randn([100, 2], 1.0, rng);
                best_of_samples(mu.data(), sd.data(), noise.data())
            }
            None => {
                let noise = Tensor::randn([1, 2], 1.0, rng);
                dist.rsample(&noise).0.value()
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

/// The module a loss term of [`Agent::train_step`] trains, for divergence messages.
fn module_of_loss(term: &str) -> &'static str {
    match term {
        "actor" | "actor_entropy" | "return" | "return_scale" => "actor",
        "value" => "value",
        _ => "world model",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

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
