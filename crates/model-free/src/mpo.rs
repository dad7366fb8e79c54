//! MPO (Abdolmaleki et al. 2018) as acme's `agents/tf/mpo` and `tf/losses/mpo.py` write it
//! (`docs/reference/algorithms.md` §8): a diagonal Gaussian policy with a softplus standard
//! deviation whose samples the environment clips, a critic on n-step returns, and target copies
//! of both, hard-updated every `target_update_period` updates.
//!
//! Per update, on a batch `(s, a, R, d, s')` and N actions `a_j ~ π_old(·|s')` of the target
//! policy, with `Q_j = Q_old(s', a_j)`:
//! - critic: `y = R + d · mean_j Q_j`, `L_Q = ½ mean (Q(s, a) − y)²`;
//! - E-step: weights `q_j = softmax_j(Q_j / η)` and the temperature dual
//!   `g(η) = η ε + η · mean_s [logsumexp_j(Q_j / η) − ln N]`; with `epsilon_penalty > 0` the
//!   action penalisation of MO-MPO adds the weights of `c_j = −‖a_j − clip(a_j, −1, 1)‖` under
//!   their own temperature;
//! - M-step, decoupled: `−mean_s Σ_j q_j [ln N(a_j; μ_θ, σ_old) + ln N(a_j; μ_old, σ_θ)]`
//!   `+ Σ_d sg(α_μ) KL_μ,d + Σ_d sg(α_σ) KL_σ,d`, with the per-dimension
//!   `KL_μ = mean_s KL(π_old ‖ N(μ_θ, σ_old))`, `KL_σ = mean_s KL(π_old ‖ N(μ_old, σ_θ))`, and the
//!   multipliers' duals `Σ_d α_μ (ε_μ − sg(KL_μ)) + Σ_d α_σ (ε_σ − sg(KL_σ))`.
//!
//! Every dual variable is `softplus(θ) + 1e-8` of a parameter θ kept ≥ −18, learned by its own
//! Adam at `dual_lr` without clipping; the actor and critic gradients are clipped to global norm
//! `grad_clip` each. As in acme, the policy terms are evaluated at `s'`.

use std::f32::consts::LN_2;
use std::path::Path;

use eval::ActMode;
use nn::dist::Normal;
use nn::layers::{Init, Mlp};
use nn::optim::{clip_grad_norm, grad_norm, Adam, AdamConfig, ParamGroup, Target};
use nn::{ParamId, ParamStore, Tape, Tensor, Var};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::algorithm::{check_finite, mean_metrics, Algorithm, Metrics};
use crate::collect::Collector;
use crate::experience::{load_learner, save_learner, Experience, ExperienceParams};
pub use crate::hyperparams::MpoParams;
use crate::nets::{mlp, state_action, Act};
use crate::replay::Batch;
use crate::MfError;

/// Action dimensions (motor, steering).
const D: usize = 2;

/// Lower bound of the dual parameters θ (acme's `_MIN_LOG_TEMPERATURE`, `_MIN_LOG_ALPHA`).
const MIN_LOG_DUAL: f32 = -18.0;

// ALGO LOGIC: the E-step and M-step losses, pure functions of their inputs.

/// A dual variable from its parameter: `softplus(θ) + 1e-8`.
pub fn dual(theta: Var<'_>) -> Var<'_> {
    theta.softplus() + 1e-8
}

/// E-step: the non-parametric weights `softmax_j(Q_j / η)` (no gradient) and the temperature's
/// dual loss `η ε + η · mean_s [logsumexp_j(Q_j / η) − ln N]`, differentiable in `temperature`.
///
/// # Shapes
/// `q: [B, N]` (a constant), `temperature: [1]` → `([B, N], scalar)`.
pub fn e_step<'t>(q: &Tensor, temperature: Var<'t>, epsilon: f32) -> (Tensor, Var<'t>) {
    let tape = temperature.tape();
    let (b, n) = (q.dims()[0], q.dims()[1]);
    let tempered = tape.constant(q.clone()) / temperature;
    let weights = tempered.softmax().value();
    // logsumexp along the samples, shifted by each row's (constant) maximum.
    let row_max: Vec<f32> = tempered
        .value()
        .data()
        .chunks_exact(n)
        .map(|r| r.iter().copied().fold(f32::NEG_INFINITY, f32::max))
        .collect();
    let shift = tape.constant(Tensor::from_vec(row_max, [b, 1]));
    let lse = (tempered - shift).exp().sum_axis(1).log() + shift.reshape([b]);
    let loss = temperature * (lse.mean() + (epsilon - (n as f32).ln()));
    (weights, loss.sum())
}

/// The cost of MO-MPO's action penalisation, `−‖a − clip(a, −1, 1)‖` per sampled action.
///
/// # Shapes
/// `actions: [B, N, D]` → `[B, N]`.
pub fn penalty_cost(actions: &Tensor) -> Tensor {
    let dims = actions.dims();
    let excess = |a: &[f32]| {
        a.iter()
            .map(|v| (v - v.clamp(-1.0, 1.0)).powi(2))
            .sum::<f32>()
    };
    let cost = actions.data().chunks_exact(dims[2]);
    let cost = cost.map(|a| -excess(a).sqrt()).collect();
    Tensor::from_vec(cost, [dims[0], dims[1]])
}

/// The estimated KL between the non-parametric and the target policy per state,
/// `Σ_j q_j ln(N q_j + 1e-8)`, averaged over states (a diagnostic).
pub fn nonparametric_kl(weights: &Tensor) -> f32 {
    let n = weights.dims()[1];
    let kl = |w: &[f32]| {
        w.iter()
            .map(|q| q * (n as f32 * q + 1e-8).ln())
            .sum::<f32>()
    };
    let per_state = weights.data().chunks_exact(n).map(kl);
    per_state.sum::<f32>() / weights.dims()[0] as f32
}

/// The terms of the decoupled M-step.
pub struct MStep<'t> {
    /// Everything to minimise: `cross_entropy + kl_penalty + alpha_loss`.
    pub loss: Var<'t>,
    /// The weighted cross-entropies of the fixed-σ and fixed-μ policies.
    pub cross_entropy: Var<'t>,
    /// `Σ_d sg(α_μ) KL_μ + Σ_d sg(α_σ) KL_σ`.
    pub kl_penalty: Var<'t>,
    /// `Σ_d α_μ (ε_μ − sg(KL_μ)) + Σ_d α_σ (ε_σ − sg(KL_σ))`.
    pub alpha_loss: Var<'t>,
    /// `KL_μ` per action dimension, `[D]`.
    pub kl_mean: Tensor,
    /// `KL_σ` per action dimension, `[D]`.
    pub kl_std: Tensor,
}

/// The decoupled M-step of the `online` policy towards the weighted samples `actions` of the
/// `target` policy (constants), with the multipliers `(α_μ, α_σ)` and bounds `(ε_μ, ε_σ)`.
///
/// # Shapes
/// `online`, `target`: `[B, D]`; `actions: [B, N, D]`; `weights: [B, N]`; `alphas: [D]` each.
pub fn m_step<'t>(
    online: Normal<'t>,
    target: Normal<'t>,
    actions: Var<'t>,
    weights: &Tensor,
    (alpha_mean, alpha_std): (Var<'t>, Var<'t>),
    (epsilon_mean, epsilon_std): (f32, f32),
) -> MStep<'t> {
    let (b, d) = (weights.dims()[0], online.mean.dims()[1]);
    let w = actions.tape().constant(weights.clone());
    // Over the samples: [B, 1, D] broadcasts against the actions' [B, N, D].
    let samples = |v: Var<'t>| v.reshape([b, 1, d]);
    let cross_entropy = |mean, std| {
        let pi = Normal::new(samples(mean), samples(std));
        -(pi.log_prob(actions) * w).sum_axis(1).mean()
    };
    let cross_entropy =
        cross_entropy(online.mean, target.std) + cross_entropy(target.mean, online.std);
    // Per dimension: [B, D, 1] makes `Normal::kl`'s sum over the last axis a no-op.
    let dims = |v: Var<'t>| v.reshape([b, d, 1]);
    let old = Normal::new(dims(target.mean), dims(target.std));
    let kl = |mean, std| old.kl(&Normal::new(dims(mean), dims(std))).mean_axis(0);
    let (kl_mean, kl_std) = (kl(online.mean, target.std), kl(target.mean, online.std));
    let kl_penalty = (alpha_mean.detach() * kl_mean).sum() + (alpha_std.detach() * kl_std).sum();
    let alpha_loss = (alpha_mean * (-kl_mean.detach() + epsilon_mean)).sum()
        + (alpha_std * (-kl_std.detach() + epsilon_std)).sum();
    MStep {
        loss: cross_entropy + kl_penalty + alpha_loss,
        cross_entropy,
        kl_penalty,
        alpha_loss,
        kl_mean: kl_mean.value(),
        kl_std: kl_std.value(),
    }
}

// NETWORKS: a Gaussian head on the policy MLP, a critic on the clipped action.

/// The policy's distribution at `obs: [B, d]`: mean and `softplus(x)·init_std/ln 2 + min_std`.
fn policy<'t>(net: &Mlp, obs: Var<'t>, p: &MpoParams) -> Normal<'t> {
    let out = net.forward(obs).split_last(&[D, D]);
    Normal::new(out[0], out[1].softplus() * (p.init_std / LN_2) + p.min_std)
}

/// `Q(s, clip(a, −1, 1))` (the environment clips actions), `[B, 1]`.
fn q_value<'t>(net: &Mlp, obs: Var<'t>, action: Var<'t>) -> Var<'t> {
    net.forward(state_action(obs, action.clamp(-1.0, 1.0)))
}

/// `N` samples `μ + σ ε` per row of `mean`, `std: [B, D]` → `[B, N, D]`.
fn sample(mean: &Tensor, std: &Tensor, n: usize, rng: &mut ChaCha8Rng) -> Tensor {
    let b = mean.dims()[0];
    let mut out = Vec::with_capacity(b * n * D);
    for (m, s) in mean.data().chunks_exact(D).zip(std.data().chunks_exact(D)) {
        for _ in 0..n {
            out.extend((0..D).map(|k| m[k] + s[k] * nn::standard_normal(rng)));
        }
    }
    Tensor::from_vec(out, [b, n, D])
}

/// Each row of `x: [B, d]` repeated `n` times in a row → `[B·n, d]`.
fn tile(x: &Tensor, n: usize) -> Tensor {
    let (b, d) = (x.dims()[0], x.dims()[1]);
    let rows = x.data().chunks_exact(d);
    let data = rows.flat_map(|r| std::iter::repeat_n(r, n).flatten().copied());
    Tensor::from_vec(data.collect(), [b * n, d])
}

/// The dual parameters θ (each dual variable is `softplus(θ) + 1e-8`).
#[derive(Clone, Copy, Debug)]
struct Duals {
    temperature: ParamId,
    penalty_temperature: ParamId,
    alpha_mean: ParamId,
    alpha_std: ParamId,
}

/// An MPO learner.
pub struct Mpo {
    params: MpoParams,
    store: ParamStore,
    policy: Mlp,
    critic: Mlp,
    target_policy: Mlp,
    target_critic: Mlp,
    targets: [Target; 2],
    duals: Duals,
    policy_opt: Adam,
    critic_opt: Adam,
    dual_opt: Adam,
    exp: Experience,
    rng: ChaCha8Rng,
    /// Gradient updates done (the target copies are scheduled on it).
    updates: u64,
}

impl Mpo {
    /// A learner for `dim`-long inputs and `envs` environments.
    pub fn new(params: &MpoParams, dim: usize, envs: usize, seed: u64) -> Self {
        let p = params.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        // acme initialises the Gaussian head's weights near zero (VarianceScaling(1e-4)).
        let head = (Init::GlorotUniform, Init::Orthogonal { gain: 0.01 });
        let glorot = (Init::GlorotUniform, Init::GlorotUniform);
        let (ph, ch) = (&p.policy_hidden, &p.critic_hidden);
        let mut net = |name: &str, d_in, hidden: &[usize], d_out, inits| {
            mlp(
                &mut store,
                name,
                d_in,
                hidden,
                d_out,
                Act::Elu,
                inits,
                &mut rng,
            )
        };
        let policy = net("policy", dim, ph, 2 * D, head);
        let target_policy = net("target/policy", dim, ph, 2 * D, head);
        let critic = net("critic", dim + D, ch, 1, glorot);
        let target_critic = net("target/critic", dim + D, ch, 1, glorot);
        let targets = [
            Target::new(&mut store, "policy"),
            Target::new(&mut store, "critic"),
        ];
        let mut add = |name: &str, len: usize, v: f32| store.add(name, Tensor::full([len], v));
        let duals = Duals {
            temperature: add("dual/log_temperature", 1, p.init_log_temperature),
            penalty_temperature: add("dual/log_penalty_temperature", 1, p.init_log_temperature),
            alpha_mean: add("dual/log_alpha_mean", D, p.init_log_alpha_mean),
            alpha_std: add("dual/log_alpha_std", D, p.init_log_alpha_std),
        };
        let adam = |ids, lr| Adam::with_groups(vec![ParamGroup { ids, lr }], AdamConfig::default());
        let exp = Experience::new(ExperienceParams {
            dim,
            envs,
            capacity: p.buffer,
            n_step: p.n_step,
            gamma: p.gamma,
            start: p.min_replay,
            updates_per_step: p.updates_per_step,
            batch: p.batch,
        });
        Self {
            policy_opt: adam(store.ids_with_prefix("policy/"), p.policy_lr),
            critic_opt: adam(store.ids_with_prefix("critic/"), p.critic_lr),
            dual_opt: adam(store.ids_with_prefix("dual/"), p.dual_lr),
            params: p,
            store,
            policy,
            critic,
            target_policy,
            target_critic,
            targets,
            duals,
            exp,
            rng,
            updates: 0,
        }
    }

    /// One gradient update of the critic, the policy and the duals on `batch`.
    fn update(&mut self, batch: Batch) -> Result<Metrics, MfError> {
        let p = self.params.clone();
        if self.updates.is_multiple_of(p.target_update_period) {
            for t in &self.targets {
                t.hard_update(&mut self.store);
            }
        }
        self.updates += 1;
        let (b, n) = (batch.rewards.numel(), p.samples);
        // The target policy at s', N of its actions per state, and their target-critic values.
        let (old_mean, old_std, b_actions, b_q) = {
            let tape = Tape::inference(&self.store);
            let o_t = tape.constant(batch.next_obs.clone());
            let pi_old = policy(&self.target_policy, o_t, &p);
            let (mean, std) = (pi_old.mean.value(), pi_old.std.value());
            let actions = sample(&mean, &std, n, &mut self.rng);
            let obs = tape.constant(tile(&batch.next_obs, n));
            let a = tape.constant(actions.reshape([b * n, D]));
            let q = q_value(&self.target_critic, obs, a).value().reshape([b, n]);
            (mean, std, actions, q)
        };
        // The n-step target with the expected target value over the samples.
        let y: Vec<f32> = (b_q.data().chunks_exact(n))
            .zip(batch.rewards.data().iter().zip(batch.discounts.data()))
            .map(|(q, (r, d))| r + d * q.iter().sum::<f32>() / n as f32)
            .collect();
        let (mut grads, mut stats) = {
            let tape = Tape::new(&self.store);
            let (o_tm1, a_tm1) = (tape.constant(batch.obs), tape.constant(batch.actions));
            let q = q_value(&self.critic, o_tm1, a_tm1);
            let y = tape.constant(Tensor::from_vec(y, [b, 1]));
            let critic_loss = (q - y).square().mean() * 0.5;
            // E-step, plus the action penalisation's weights and temperature.
            let eta = dual(tape.param(self.duals.temperature));
            let (mut weights, mut temperature_loss) = e_step(&b_q, eta, p.epsilon);
            let kl_q = nonparametric_kl(&weights);
            let eta_penalty = dual(tape.param(self.duals.penalty_temperature));
            if p.epsilon_penalty > 0.0 {
                let cost = penalty_cost(&b_actions);
                let (w, loss) = e_step(&cost, eta_penalty, p.epsilon_penalty);
                weights = weights.zip_map(&w, |a, b| a + b);
                temperature_loss = temperature_loss + loss;
            }
            // M-step.
            let online = policy(&self.policy, tape.constant(batch.next_obs), &p);
            let old = Normal::new(tape.constant(old_mean), tape.constant(old_std));
            let alpha_mean = dual(tape.param(self.duals.alpha_mean));
            let alpha_std = dual(tape.param(self.duals.alpha_std));
            let ms = m_step(
                online,
                old,
                tape.constant(b_actions),
                &weights,
                (alpha_mean, alpha_std),
                (p.epsilon_mean, p.epsilon_std),
            );
            // The critic, policy and dual losses share no parameters: one backward pass.
            let loss = critic_loss + ms.loss + temperature_loss;
            let mean_of = |t: &Tensor| t.data().iter().sum::<f32>() / t.numel() as f32;
            let stats = vec![
                ("critic_loss", critic_loss.item()),
                ("policy_loss", ms.cross_entropy.item()),
                ("kl_penalty", ms.kl_penalty.item()),
                ("alpha_loss", ms.alpha_loss.item()),
                ("temperature_loss", temperature_loss.item()),
                ("temperature", eta.item()),
                ("penalty_temperature", eta_penalty.item()),
                ("alpha_mean", mean_of(&alpha_mean.value())),
                ("alpha_std", mean_of(&alpha_std.value())),
                ("kl_mean", mean_of(&ms.kl_mean)),
                ("kl_std", mean_of(&ms.kl_std)),
                ("kl_q_rel", kl_q / p.epsilon),
                ("q_mean", mean_of(&q.value())),
                ("target_q_mean", mean_of(&b_q)),
                ("policy_std", mean_of(&online.std.value())),
            ];
            (tape.backward(loss)?, stats)
        };
        let critic_norm = clip_grad_norm(&mut grads, &self.critic_opt.ids(), p.grad_clip);
        let policy_norm = clip_grad_norm(&mut grads, &self.policy_opt.ids(), p.grad_clip);
        let dual_norm = grad_norm(&grads, &self.dual_opt.ids());
        stats.extend([
            ("critic_grad_norm", critic_norm),
            ("policy_grad_norm", policy_norm),
            ("dual_grad_norm", dual_norm),
        ]);
        let m = stats
            .into_iter()
            .map(|(k, v)| (k.to_string(), f64::from(v)));
        let m = check_finite("mpo", m.collect())?;
        self.critic_opt.step(&mut self.store, &grads);
        self.policy_opt.step(&mut self.store, &grads);
        self.dual_opt.step(&mut self.store, &grads);
        for id in self.dual_opt.ids() {
            let theta = self.store.get(id).map(|v| v.max(MIN_LOG_DUAL));
            self.store.set(id, theta);
        }
        Ok(m)
    }
}

run::impl_learner!(Mpo, store, [policy_opt, critic_opt, dual_opt]);

impl Algorithm for Mpo {
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]> {
        let (mean, std) = {
            let tape = Tape::inference(&self.store);
            let pi = policy(&self.policy, tape.constant(obs.clone()), &self.params);
            (pi.mean.value(), pi.std.value())
        };
        let rows = mean.data().chunks_exact(D).zip(std.data().chunks_exact(D));
        rows.map(|(m, s)| match mode {
            ActMode::Mode => [m[0].clamp(-1.0, 1.0), m[1].clamp(-1.0, 1.0)],
            ActMode::Sample => [0, 1].map(|k| m[k] + s[k] * nn::standard_normal(&mut self.rng)),
        })
        .collect()
    }

    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError> {
        let actions = if self.exp.learning(collector.steps()) {
            let obs = collector.obs().clone();
            self.act(&obs, ActMode::Sample)
        } else {
            Experience::random_actions(collector.len(), &mut self.rng)
        };
        let updates = self.exp.add(&collector.step(actions)?, collector.steps());
        let mut all = Vec::with_capacity(updates);
        for _ in 0..updates {
            let batch = self.exp.sample(&mut self.rng);
            all.push(self.update(batch)?);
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
        // The critic, the target networks and the dual variables only train.
        &["policy"]
    }

    fn on_reset(&mut self) {
        self.exp.on_reset();
    }
}
