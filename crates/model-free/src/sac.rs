//! SAC (Haarnoja et al. 2018) as CleanRL's `sac_continuous_action.py` writes it
//! (`docs/reference/algorithms.md` §10): twin Q critics with Polyak targets, a tanh-Normal actor
//! whose log-std is squashed into `[−5, 2]`, and a temperature α learned towards a target entropy.
//!
//! Per update, on a batch `(s, a, R, d, s')` of the replay (`d = γ`, or 0 after a wall hit; a time
//! limit bootstraps):
//! - soft target: `y = R + d·(min_k Q̄_k(s', ã') − α log π(ã'|s'))`, `ã' ~ π(·|s')`;
//! - critics: `L_Q = mean (Q_1(s, a) − y)² + mean (Q_2(s, a) − y)²` (CleanRL's two MSEs);
//! - actor, every `policy_frequency` updates and then that many times:
//!   `L_π = mean [α log π(ã|s) − min_k Q_k(s, ã)]`, `ã = tanh(μ + σε)` reparameterised;
//! - temperature, after each actor step on a fresh sample: `L_α = −mean [α (log π(ã|s) + H̄)]`
//!   (CleanRL's form, α = exp(log α) and log α optimised);
//! - targets: `θ̄ ← (1 − τ)θ̄ + τθ` after every update.
//!
//! `log π(a|s) = log N(u; μ, σ) − Σ 2(log 2 − u − softplus(−2u))` for `a = tanh u`, the stable
//! form of the change-of-variables term (CleanRL adds 1e-6 inside `log(1 − tanh² u)` instead).
//! The actor is one MLP with a 4-wide output (means, then log-stds): the same function as
//! CleanRL's shared trunk with two linear heads. Weights start as PyTorch's `nn.Linear`.

use std::path::Path;

use eval::ActMode;
use nn::dist::TanhNormal;
use nn::layers::{Init, Mlp};
use nn::optim::{grad_norm, Adam, AdamConfig, Target};
use nn::{ParamId, ParamStore, Tape, Tensor, Var};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::algorithm::{check_finite, mean_metrics, Algorithm, Metrics};
use crate::collect::Collector;
use crate::experience::{load_learner, save_learner, Experience, ExperienceParams};
pub use crate::hyperparams::SacParams;
use crate::nets::{mlp, state_action};
use crate::replay::Batch;
use crate::MfError;

/// Bounds of the actor's log-std (CleanRL's `LOG_STD_MIN`, `LOG_STD_MAX`).
const LOG_STD: (f32, f32) = (-5.0, 2.0);

/// A SAC learner.
pub struct Sac {
    params: SacParams,
    store: ParamStore,
    actor: Mlp,
    critics: [Mlp; 2],
    target_critics: [Mlp; 2],
    target: Target,
    log_alpha: ParamId,
    actor_ids: Vec<ParamId>,
    critic_ids: Vec<ParamId>,
    actor_opt: Adam,
    q_opt: Adam,
    alpha_opt: Adam,
    exp: Experience,
    rng: ChaCha8Rng,
    /// Critic updates so far (the delayed actor update counts them).
    updates: u64,
}

impl Sac {
    /// A learner for `dim`-long inputs and `envs` environments.
    pub fn new(params: &SacParams, dim: usize, envs: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let (h, act) = (&params.hidden, params.activation);
        let init = (Init::TorchDefault, Init::TorchDefault);
        let actor = mlp(&mut store, "actor", dim, h, 4, act, init, &mut rng);
        let mut critic = |store: &mut ParamStore, name: &str| {
            mlp(store, name, dim + 2, h, 1, act, init, &mut rng)
        };
        let critics = [
            critic(&mut store, "critic/1"),
            critic(&mut store, "critic/2"),
        ];
        let target_critics = [
            critic(&mut store, "target/critic/1"),
            critic(&mut store, "target/critic/2"),
        ];
        let target = Target::new(&mut store, "critic");
        let log_alpha = store.add("log_alpha", Tensor::full([1], params.alpha.ln()));
        let actor_ids = store.ids_with_prefix("actor/");
        let critic_ids = store.ids_with_prefix("critic/");
        let adam = |ids: Vec<ParamId>, lr: f32| {
            Adam::new(
                ids,
                AdamConfig {
                    lr,
                    ..AdamConfig::default()
                },
            )
        };
        Self {
            actor_opt: adam(actor_ids.clone(), params.policy_lr),
            q_opt: adam(critic_ids.clone(), params.q_lr),
            alpha_opt: adam(vec![log_alpha], params.q_lr),
            exp: Experience::new(ExperienceParams {
                dim,
                envs,
                capacity: params.buffer,
                n_step: 1,
                gamma: params.gamma,
                start: params.learning_starts,
                updates_per_step: params.updates_per_step,
                batch: params.batch,
            }),
            params: params.clone(),
            store,
            actor,
            critics,
            target_critics,
            target,
            log_alpha,
            actor_ids,
            critic_ids,
            rng,
            updates: 0,
        }
    }

    /// The parameters (actor, critics, their targets, log α).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The parameters, e.g. to set known weights.
    pub fn store_mut(&mut self) -> &mut ParamStore {
        &mut self.store
    }

    /// The temperature α.
    pub fn alpha(&self) -> f32 {
        self.store.get(self.log_alpha).data()[0].exp()
    }

    /// `π(·|s)` for `obs: [B, d]`: log-std `= −5 + 3.5·(tanh(raw) + 1)`, in `[−5, 2]`.
    fn policy<'t>(&self, obs: Var<'t>) -> TanhNormal<'t> {
        let out = self.actor.forward(obs);
        let (lo, hi) = LOG_STD;
        let log_std = out
            .slice_last(2, 2)
            .tanh()
            .affine(0.5 * (hi - lo), 0.5 * (hi + lo));
        TanhNormal::new(out.slice_last(0, 2), log_std.exp())
    }

    /// A reparameterised action `tanh(μ + σε)` for standard-normal `noise: [B, 2]`, and its
    /// log-probability `[B]`.
    fn sample<'t>(&self, obs: Var<'t>, noise: &Tensor) -> (Var<'t>, Var<'t>) {
        let pi = self.policy(obs);
        let (a, u) = pi.rsample(noise);
        (a, pi.log_prob_pre_tanh(u))
    }

    /// Reparameterised actions `tanh(μ + σ·noise)`, `[B, 2]`, and their log-probabilities `[B]`,
    /// without gradients.
    pub fn sample_actions(&self, obs: &Tensor, noise: &Tensor) -> (Tensor, Tensor) {
        let tape = Tape::inference(&self.store);
        let (a, logp) = self.sample(tape.constant(obs.clone()), noise);
        (a.value(), logp.value())
    }

    /// The soft Q target `y = R + d·(min_k Q̄_k(s', ã') − α log π(ã'|s'))`, `[B]`, with
    /// `ã' = tanh(μ(s') + σ(s')·noise)`.
    pub fn soft_target(&self, b: &Batch, noise: &Tensor) -> Tensor {
        let tape = Tape::inference(&self.store);
        let next = tape.constant(b.next_obs.clone());
        let (a, logp) = self.sample(next, noise);
        let [q1, q2] = self.target_critics.each_ref().map(|q| value(q, next, a));
        let soft = min(q1, q2) - logp * self.alpha();
        let (r, d) = (
            tape.constant(b.rewards.clone()),
            tape.constant(b.discounts.clone()),
        );
        (r + d * soft).value()
    }

    /// The critics' loss `Σ_k mean (Q_k(s, a) − y)²`, and `Q_1(s, a)`, `Q_2(s, a)`.
    pub fn critic_loss<'t>(
        &self,
        tape: &'t Tape<'t>,
        b: &Batch,
        y: &Tensor,
    ) -> (Var<'t>, [Var<'t>; 2]) {
        let (s, a, y) = (
            tape.constant(b.obs.clone()),
            tape.constant(b.actions.clone()),
            tape.constant(y.clone()),
        );
        let q = self.critics.each_ref().map(|net| value(net, s, a));
        ((q[0] - y).square().mean() + (q[1] - y).square().mean(), q)
    }

    /// The actor's loss `mean [α log π(ã|s) − min_k Q_k(s, ã)]` with `ã = tanh(μ + σ·noise)`,
    /// and `log π(ã|s)`.
    pub fn actor_loss<'t>(
        &self,
        tape: &'t Tape<'t>,
        obs: &Tensor,
        noise: &Tensor,
    ) -> (Var<'t>, Var<'t>) {
        let s = tape.constant(obs.clone());
        let (a, logp) = self.sample(s, noise);
        let [q1, q2] = self.critics.each_ref().map(|net| value(net, s, a));
        ((logp * self.alpha() - min(q1, q2)).mean(), logp)
    }

    /// The temperature's loss `−mean [α (log π + H̄)]` for log-probabilities `logp: [B]` of the
    /// current actor (constants), differentiable in log α.
    pub fn alpha_loss<'t>(&self, tape: &'t Tape<'t>, logp: &Tensor) -> Var<'t> {
        let logp = tape.constant(logp.clone());
        -(tape.param(self.log_alpha).exp() * (logp + self.params.target_entropy)).mean()
    }

    /// The replay and update schedule, the generator and the update count (what MBPO drives
    /// SAC's loop with).
    pub(crate) fn parts_mut(&mut self) -> (&mut Experience, &mut ChaCha8Rng, &mut u64) {
        (&mut self.exp, &mut self.rng, &mut self.updates)
    }

    /// The replay and update schedule, the generator and the update count.
    pub(crate) fn parts(&self) -> (&Experience, &ChaCha8Rng, u64) {
        (&self.exp, &self.rng, self.updates)
    }

    /// One update on batch `b`: the critics always, the actor and α when due, then the targets.
    /// Critic metrics go to `q_m`, actor metrics to `pi_m` (they are averaged apart, as the actor
    /// is not updated every time).
    pub(crate) fn update(
        &mut self,
        b: &Batch,
        q_m: &mut Vec<Metrics>,
        pi_m: &mut Vec<Metrics>,
    ) -> Result<(), MfError> {
        let n = b.rewards.numel();
        let noise = Tensor::randn([n, 2], 1.0, &mut self.rng);
        let y = self.soft_target(b, &noise);
        let mut m = Metrics::from([("q_target".to_string(), mean(&y))]);
        let grads = {
            let tape = Tape::new(&self.store);
            let (loss, [q1, q2]) = self.critic_loss(&tape, b, &y);
            m.insert("q_loss".into(), f64::from(loss.item()));
            m.insert("q1".into(), mean(&q1.value()));
            m.insert("q2".into(), mean(&q2.value()));
            tape.backward_for(loss, &self.critic_ids)?
        };
        m.insert(
            "q_grad_norm".into(),
            f64::from(grad_norm(&grads, &self.critic_ids)),
        );
        q_m.push(check_finite("sac", m)?);
        self.q_opt.step(&mut self.store, &grads);
        self.updates += 1;
        // Every `policy_frequency` critic updates, that many actor (and temperature) updates.
        let every = self.params.policy_frequency as u64;
        let due = if self.updates.is_multiple_of(every) {
            every
        } else {
            0
        };
        for _ in 0..due {
            let noise = Tensor::randn([n, 2], 1.0, &mut self.rng);
            let mut m = Metrics::new();
            let grads = {
                let tape = Tape::new(&self.store);
                let (loss, logp) = self.actor_loss(&tape, &b.obs, &noise);
                m.insert("actor_loss".into(), f64::from(loss.item()));
                m.insert("entropy".into(), -mean(&logp.value()));
                tape.backward_for(loss, &self.actor_ids)?
            };
            m.insert(
                "actor_grad_norm".into(),
                f64::from(grad_norm(&grads, &self.actor_ids)),
            );
            let mut m = check_finite("sac", m)?;
            self.actor_opt.step(&mut self.store, &grads);
            if self.params.autotune {
                // CleanRL draws a fresh sample from the updated actor.
                let noise = Tensor::randn([n, 2], 1.0, &mut self.rng);
                let (_, logp) = self.sample_actions(&b.obs, &noise);
                let grads = {
                    let tape = Tape::new(&self.store);
                    let loss = self.alpha_loss(&tape, &logp);
                    m.insert("alpha_loss".into(), f64::from(loss.item()));
                    tape.backward_for(loss, &[self.log_alpha])?
                };
                m = check_finite("sac", m)?;
                self.alpha_opt.step(&mut self.store, &grads);
            }
            pi_m.push(m);
        }
        self.target.soft_update(&mut self.store, self.params.tau);
        Ok(())
    }
}

/// `Q(s, a)` of `net`, `[B]`.
fn value<'t>(net: &Mlp, s: Var<'t>, a: Var<'t>) -> Var<'t> {
    let q = net.forward(state_action(s, a));
    let b = q.dims()[0];
    q.reshape([b])
}

/// The elementwise minimum of two values of one shape.
fn min<'t>(a: Var<'t>, b: Var<'t>) -> Var<'t> {
    let lower = a
        .value()
        .zip_map(&b.value(), |x, y| f32::from(u8::from(x <= y)));
    a.where_mask(&lower, b)
}

/// The mean of a tensor, in f64.
fn mean(t: &Tensor) -> f64 {
    t.sum_all() / t.numel().max(1) as f64
}

/// Rows of a `[n, 2]` tensor as actions.
fn pairs(t: &Tensor) -> Vec<[f32; 2]> {
    t.data().chunks_exact(2).map(|a| [a[0], a[1]]).collect()
}

run::impl_learner!(Sac, store, [actor_opt, q_opt, alpha_opt]);

impl Algorithm for Sac {
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]> {
        let n = obs.dims()[0];
        match mode {
            ActMode::Mode => {
                let tape = Tape::inference(&self.store);
                pairs(&self.policy(tape.constant(obs.clone())).mode().value())
            }
            ActMode::Sample => {
                let noise = Tensor::randn([n, 2], 1.0, &mut self.rng);
                pairs(&self.sample_actions(obs, &noise).0)
            }
        }
    }

    /// Steps every environment until updates are due (one step before learning starts), then
    /// does them.
    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError> {
        let (mut q_m, mut pi_m) = (Vec::new(), Vec::new());
        loop {
            let learning = self.exp.learning(collector.steps());
            let actions = if learning {
                self.act(collector.obs(), ActMode::Sample)
            } else {
                Experience::random_actions(collector.len(), &mut self.rng)
            };
            let updates = self.exp.add(&collector.step(actions)?, collector.steps());
            for _ in 0..updates {
                let b = self.exp.sample(&mut self.rng);
                self.update(&b, &mut q_m, &mut pi_m)?;
            }
            if updates > 0 || !learning {
                break;
            }
        }
        let mut m = mean_metrics(&q_m);
        m.extend(mean_metrics(&pi_m));
        if !q_m.is_empty() {
            m.insert("alpha".into(), f64::from(self.alpha()));
        }
        Ok(m)
    }

    fn save(&self, dir: &Path) -> Result<(), MfError> {
        save_learner(dir, self, &self.exp, &self.rng, self.updates)
    }

    fn load(&mut self, dir: &Path) -> Result<(), MfError> {
        let (rng, updates) = load_learner(dir, self)?;
        self.exp.load(dir)?;
        (self.rng, self.updates) = (rng, updates);
        Ok(())
    }

    fn acting_groups(&self) -> &'static [&'static str] {
        // The twin critics, their targets and the temperature only train.
        &["actor"]
    }

    fn on_reset(&mut self) {
        self.exp.on_reset();
    }
}
