//! D4PG (Barth-Maron et al. 2018) as acme's `agents/tf/d4pg` writes it
//! (`docs/reference/algorithms.md` §7): a categorical (C51) critic on n-step returns, a
//! deterministic tanh actor explored with Gaussian noise, hard-copied target networks, and
//! global-norm gradient clipping of both networks.
//!
//! Per update, on a batch `(o_{t−1}, a, R, d, o_t)` of n-step transitions (`R = Σ_k γ^k r`,
//! `d = γ^n`, `γ^k` at a time limit, 0 after a wall hit):
//! - targets are copied from the online networks every `target_update_period` updates;
//! - critic: the target atoms `z'_j = clip(R + d·z_j, vmin, vmax)` with the target critic's
//!   probabilities `p_j` at `(o_t, π̄(o_t))` are projected onto the support ([`project`]), and
//!   `L_Z = −mean Σ_i m_i log softmax(Z(o_{t−1}, a))_i`;
//! - actor (DPG through the critic's mean, at `o_t` as acme does):
//!   `L_π = mean ½‖π(o_t) − sg(π(o_t) + clip₁(∂E[Z(o_t, a)]/∂a))‖²`, where `clip₁` scales each
//!   row of dq/da to norm at most 1; its gradient is `−clip₁(dq/da)·∂π/∂θ`;
//! - both gradients are computed before either network moves and clipped to global norm
//!   `grad_clip`.
//!
//! Acting: `a = clip(π(o) + N(0, σ²), −1, 1)` (the clipped action is what the replay keeps, as
//! acme's `ClipToSpec`), the mode `π(o)`. D4PG's "many actors feeding one replay" is the VecEnv's
//! environments: every environment's steps go through one n-step adder into one replay. Until
//! `min_replay` agent steps the actions are uniform random (the off-policy schedule of
//! [`crate::experience`]; acme acts with its noisy initial policy instead).
//!
//! Networks: acme's LayerNorm-MLPs ([`LayerNormMlp`]: Linear, LayerNorm, tanh, then ELU
//! layers), actor `o → policy_hidden → 2 → tanh`, critic `[o, a] → critic_hidden → atoms`
//! logits. Weights start as PyTorch's `nn.Linear` (the range of acme's `uniform_scaling`; the
//! biases are not zero), the actor's output layer near zero (acme's `NearZeroInitializedLinear`).
//! Without the LayerNorm the actor's tanh saturated on some seeds of the ring test and stopped
//! learning.

use std::path::Path;

use eval::ActMode;
use nn::layers::Init;
use nn::optim::{clip_grad_norm, Adam, AdamConfig, Target};
use nn::{ParamId, ParamStore, Tape, Tensor, Var};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::algorithm::{check_finite, mean_metrics, Algorithm, Metrics};
use crate::collect::Collector;
use crate::experience::{load_learner, save_learner, Experience, ExperienceParams};
pub use crate::hyperparams::D4pgParams;
use crate::nets::{state_action, LayerNormMlp};
use crate::replay::Batch;
use crate::MfError;

/// A D4PG learner.
pub struct D4pg {
    params: D4pgParams,
    store: ParamStore,
    actor: LayerNormMlp,
    critic: LayerNormMlp,
    target_actor: LayerNormMlp,
    target_critic: LayerNormMlp,
    targets: [Target; 2],
    /// The atoms `z_i`, evenly spaced on `[vmin, vmax]`.
    support: Vec<f32>,
    actor_ids: Vec<ParamId>,
    critic_ids: Vec<ParamId>,
    actor_opt: Adam,
    critic_opt: Adam,
    exp: Experience,
    rng: ChaCha8Rng,
    /// Updates so far (the hard target copies count them).
    updates: u64,
}

impl D4pg {
    /// A learner for `dim`-long inputs and `envs` environments.
    pub fn new(params: &D4pgParams, dim: usize, envs: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let p = params;
        let (ph, ch) = (&p.policy_hidden, &p.critic_hidden);
        let actor_init = (Init::TorchDefault, Init::Orthogonal { gain: 0.01 });
        let critic_init = (Init::TorchDefault, Init::TorchDefault);
        let actor = |store: &mut ParamStore, name: &str, rng: &mut ChaCha8Rng| {
            LayerNormMlp::new(store, name, (dim, ph, 2), actor_init, rng)
        };
        let online_actor = actor(&mut store, "actor", &mut rng);
        let target_actor = actor(&mut store, "target/actor", &mut rng);
        let critic = |store: &mut ParamStore, name: &str, rng: &mut ChaCha8Rng| {
            LayerNormMlp::new(store, name, (dim + 2, ch, p.atoms), critic_init, rng)
        };
        let online_critic = critic(&mut store, "critic", &mut rng);
        let target_critic = critic(&mut store, "target/critic", &mut rng);
        let targets = [
            Target::new(&mut store, "actor"),
            Target::new(&mut store, "critic"),
        ];
        let step = (p.vmax - p.vmin) / (p.atoms - 1) as f32;
        let support = (0..p.atoms).map(|i| p.vmin + step * i as f32).collect();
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
            actor_opt: adam(actor_ids.clone(), p.policy_lr),
            critic_opt: adam(critic_ids.clone(), p.critic_lr),
            exp: Experience::new(ExperienceParams {
                dim,
                envs,
                capacity: p.buffer,
                n_step: p.n_step,
                gamma: p.gamma,
                start: p.min_replay,
                updates_per_step: p.updates_per_step,
                batch: p.batch,
            }),
            params: p.clone(),
            store,
            actor: online_actor,
            critic: online_critic,
            target_actor,
            target_critic,
            targets,
            support,
            actor_ids,
            critic_ids,
            rng,
            updates: 0,
        }
    }

    /// The parameters (actor, critic and their targets).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The parameters, e.g. to set known weights.
    pub fn store_mut(&mut self) -> &mut ParamStore {
        &mut self.store
    }

    /// The atoms of the value distribution.
    pub fn support(&self) -> &[f32] {
        &self.support
    }

    /// The deterministic action `tanh(net(obs))`, `[B, 2]`.
    fn policy<'t>(net: &LayerNormMlp, obs: Var<'t>) -> Var<'t> {
        net.forward(obs).tanh()
    }

    /// The critic's mean `E[Z] = Σ_i softmax(logits)_i z_i`, `[B]`.
    fn expected<'t>(&self, logits: Var<'t>) -> Var<'t> {
        let z = logits
            .tape()
            .constant(Tensor::from_slice(&self.support, [self.support.len()]));
        (logits.softmax() * z).sum_axis(1)
    }

    /// The projected target distribution `m`, `[B, atoms]`: the target critic at
    /// `(o_t, π̄(o_t))`, shifted by the n-step rewards and discounts of `b`.
    pub fn target_distribution(&self, b: &Batch) -> Tensor {
        let tape = Tape::inference(&self.store);
        let next = tape.constant(b.next_obs.clone());
        let a = Self::policy(&self.target_actor, next);
        let probs = self
            .target_critic
            .forward(state_action(next, a))
            .softmax()
            .value();
        let m = project(
            &self.support,
            probs.data(),
            b.rewards.data(),
            b.discounts.data(),
        );
        Tensor::from_vec(m, probs.shape())
    }

    /// The critic's loss `−mean Σ_i m_i log softmax(Z(o_{t−1}, a))_i` against `target` (from
    /// [`D4pg::target_distribution`]), and `E[Z(o_{t−1}, a)]`.
    pub fn critic_loss<'t>(
        &self,
        tape: &'t Tape<'t>,
        b: &Batch,
        target: &Tensor,
    ) -> (Var<'t>, Var<'t>) {
        let (s, a) = (
            tape.constant(b.obs.clone()),
            tape.constant(b.actions.clone()),
        );
        let logits = self.critic.forward(state_action(s, a));
        (cross_entropy(logits, target), self.expected(logits))
    }

    /// acme's DPG loss at `obs`, `mean ½‖π(o) − sg(π(o) + clip₁(dq/da))‖²`, with the rows of
    /// `dq/da = ∂E[Z(o, a)]/∂a` at `a = π(o)` scaled to norm at most 1; also the mean norm of
    /// dq/da before that and the mean `E[Z(o, π(o))]`.
    ///
    /// # Errors
    /// [`MfError::Nn`] from the backward pass.
    pub fn policy_loss<'t>(
        &self,
        tape: &'t Tape<'t>,
        obs: &Tensor,
    ) -> Result<(Var<'t>, f64, f64), MfError> {
        let s = tape.constant(obs.clone());
        let a = Self::policy(&self.actor, s);
        let a_leaf = tape.leaf(a.value());
        let q = self.expected(self.critic.forward(state_action(s, a_leaf)));
        let grads = tape.backward_retain_for(q.sum(), &[])?;
        let dqda = grads
            .wrt(a_leaf)
            .expect("dq/da flows into the action")
            .clone();
        let mut norms = 0.0;
        let mut goal = a.value().into_vec();
        for (g, d) in goal.chunks_exact_mut(2).zip(dqda.data().chunks_exact(2)) {
            let norm = d[0].hypot(d[1]);
            let scale = 1.0 / norm.max(1.0);
            norms += f64::from(norm);
            g.iter_mut().zip(d).for_each(|(g, d)| *g += scale * d);
        }
        let n = goal.len() / 2;
        let goal = tape.constant(Tensor::from_vec(goal, [n, 2]));
        let loss = ((goal - a).square().sum_axis(1) * 0.5).mean();
        Ok((loss, norms / n.max(1) as f64, mean(&q.value())))
    }

    /// One update on batch `b`.
    fn update(&mut self, b: &Batch) -> Result<Metrics, MfError> {
        if self
            .updates
            .is_multiple_of(self.params.target_update_period)
        {
            self.targets
                .iter()
                .for_each(|t| t.hard_update(&mut self.store));
        }
        self.updates += 1;
        let mut m = Metrics::new();
        let target = self.target_distribution(b);
        let mut critic_grads = {
            let tape = Tape::new(&self.store);
            let (loss, q) = self.critic_loss(&tape, b, &target);
            m.insert("critic_loss".into(), f64::from(loss.item()));
            m.insert("q".into(), mean(&q.value()));
            tape.backward_for(loss, &self.critic_ids)?
        };
        // acme evaluates the policy at the batch's next observations.
        let mut actor_grads = {
            let tape = Tape::new(&self.store);
            let (loss, dqda_norm, q_policy) = self.policy_loss(&tape, &b.next_obs)?;
            m.insert("policy_loss".into(), f64::from(loss.item()));
            m.insert("dqda_norm".into(), dqda_norm);
            m.insert("q_policy".into(), q_policy);
            tape.backward_for(loss, &self.actor_ids)?
        };
        let clip = self.params.grad_clip;
        let norm = clip_grad_norm(&mut critic_grads, &self.critic_ids, clip);
        m.insert("critic_grad_norm".into(), f64::from(norm));
        let norm = clip_grad_norm(&mut actor_grads, &self.actor_ids, clip);
        m.insert("actor_grad_norm".into(), f64::from(norm));
        let m = check_finite("d4pg", m)?;
        self.critic_opt.step(&mut self.store, &critic_grads);
        self.actor_opt.step(&mut self.store, &actor_grads);
        Ok(m)
    }
}

/// The C51 (L2) projection of the distributions `probs: [B, K]` on the shifted atoms
/// `z'_j = clip(r_b + d_b·z_j, z_0, z_{K−1})` back onto the `support` `z: [K]` (increasing):
/// `m_bi = Σ_j p_bj·[1 − |z'_j − z_i| / Δ_i]₀¹`, where `Δ_i` is the gap to `z_i`'s neighbour on
/// `z'_j`'s side (acme's `l2_project`, which allows uneven spacing). Row `b` of the result sums to
/// the mass of row `b` of `probs`.
///
/// # Panics
/// If the lengths disagree.
pub fn project(support: &[f32], probs: &[f32], rewards: &[f32], discounts: &[f32]) -> Vec<f32> {
    let k = support.len();
    assert!(
        probs.len() == rewards.len() * k && rewards.len() == discounts.len(),
        "project: {} probabilities for {} atoms, {} rewards, {} discounts",
        probs.len(),
        k,
        rewards.len(),
        discounts.len()
    );
    let (lo, hi) = (support[0], support[k - 1]);
    // Inverse gaps to the next atom above and below (0 at the ends, where clipping keeps every
    // shifted atom on the support's side).
    let inv = |gap: f32| if gap > 0.0 { 1.0 / gap } else { 0.0 };
    let up: Vec<f32> = (0..k)
        .map(|i| inv(support[(i + 1).min(k - 1)] - support[i]))
        .collect();
    let down: Vec<f32> = (0..k)
        .map(|i| inv(support[i] - support[i.saturating_sub(1)]))
        .collect();
    let mut out = vec![0.0; probs.len()];
    for (b, (m, p)) in out
        .chunks_exact_mut(k)
        .zip(probs.chunks_exact(k))
        .enumerate()
    {
        for (&z, &pj) in support.iter().zip(p) {
            let shifted = (rewards[b] + discounts[b] * z).clamp(lo, hi);
            for (i, mi) in m.iter_mut().enumerate() {
                let delta = shifted - support[i];
                let dist = if delta >= 0.0 {
                    delta * up[i]
                } else {
                    -delta * down[i]
                };
                *mi += pj * (1.0 - dist).clamp(0.0, 1.0);
            }
        }
    }
    out
}

/// The cross-entropy `−mean_b Σ_i target_bi log softmax(logits_b)_i`.
pub fn cross_entropy<'t>(logits: Var<'t>, target: &Tensor) -> Var<'t> {
    let b = logits.dims()[0];
    let m = logits.tape().constant(target.clone());
    -(m * logits.log_softmax()).sum() * (1.0 / b as f32)
}

/// The mean of a tensor, in f64.
fn mean(t: &Tensor) -> f64 {
    t.sum_all() / t.numel().max(1) as f64
}

run::impl_learner!(D4pg, store, [actor_opt, critic_opt]);

impl Algorithm for D4pg {
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]> {
        let a = {
            let tape = Tape::inference(&self.store);
            Self::policy(&self.actor, tape.constant(obs.clone())).value()
        };
        let sigma = self.params.sigma;
        a.data()
            .chunks_exact(2)
            .map(|a| match mode {
                ActMode::Mode => [a[0], a[1]],
                ActMode::Sample => [0, 1]
                    .map(|j| (a[j] + sigma * nn::standard_normal(&mut self.rng)).clamp(-1.0, 1.0)),
            })
            .collect()
    }

    /// Steps every environment until an update is due (one step before learning starts), then
    /// does the updates due.
    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError> {
        let mut all = Vec::new();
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
                all.push(self.update(&b)?);
            }
            if updates > 0 || !learning {
                break;
            }
        }
        Ok(mean_metrics(&all))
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
        // The distributional critic and both target networks only train.
        &["actor"]
    }

    fn on_reset(&mut self) {
        self.exp.on_reset();
    }
}
