//! PPO (Schulman et al. 2017) as CleanRL's `ppo_continuous_action.py` writes it
//! (`docs/reference/algorithms.md` §9): VecEnv rollouts, GAE, the clipped surrogate, an optionally
//! clipped value loss, minibatch epochs, a state-independent log-std and an unsquashed Gaussian
//! whose samples the environment clips.
//!
//! Losses, per minibatch (ρ = π(a|s)/π_old(a|s), Â standardised per minibatch):
//! - policy: `L_π = −mean min(ρ Â, clip(ρ, 1 − ε, 1 + ε) Â)`
//! - value: `L_V = ½ mean max((V − R)², (V_old + clip(V − V_old, −ε, ε) − R)²)`
//! - total: `L = L_π − c_e·H[π] + c_v·L_V`, gradients clipped to global norm `max_grad_norm`.
//!
//! GAE: `δ_t = r_t + γ(1 − done_t) V_{t+1} − V_t`, `Â_t = δ_t + γλ(1 − done_t) Â_{t+1}`,
//! `R_t = Â_t + V_t`. A time limit is not a terminal state: its reward gets `γ V(s_last)` added
//! (the bootstrap CleanRL omits), so only wall hits end the return.

use std::path::Path;

use eval::{ActMode, RngState};
use nn::layers::{Init, Mlp};
use nn::optim::{clip_grad_norm, Adam, AdamConfig};
use nn::{ParamId, ParamStore, Tape, Tensor};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::algorithm::{check_finite, mean_metrics, Algorithm, Metrics};
use crate::checkpoint::{load_json, save_json};
use crate::collect::Collector;
pub use crate::hyperparams::PpoParams;
use crate::nets::mlp;
use crate::obs::RunningNorm;
use crate::MfError;
use run::Learner;

/// ln √(2π).
const HALF_LN_2PI: f32 = 0.918_938_5;

/// The generator and reward statistics a checkpoint keeps beside the weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct PpoState {
    rng: RngState,
    returns: Vec<f64>,
    reward_norm: RunningNorm,
    updates: u64,
}

/// A PPO learner.
pub struct Ppo {
    params: PpoParams,
    store: ParamStore,
    actor: Mlp,
    critic: Mlp,
    log_std: ParamId,
    opt: Adam,
    rng: ChaCha8Rng,
    /// Discounted return of each environment's running episode (for reward scaling).
    returns: Vec<f64>,
    reward_norm: RunningNorm,
    total_steps: u64,
    updates: u64,
}

/// One rollout, time-major `[T, n]`.
struct Rollout {
    obs: Vec<f32>,
    actions: Vec<f32>,
    logp: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
}

impl Ppo {
    /// A learner for `dim`-long inputs and `envs` environments, annealing over `total_steps`.
    pub fn new(params: &PpoParams, dim: usize, envs: usize, total_steps: u64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let sqrt2 = Init::Orthogonal { gain: 2f32.sqrt() };
        let (h, act) = (&params.hidden, params.activation);
        let actor_init = (sqrt2, Init::Orthogonal { gain: 0.01 });
        let actor = mlp(&mut store, "actor", dim, h, 2, act, actor_init, &mut rng);
        let critic_init = (sqrt2, Init::Orthogonal { gain: 1.0 });
        let critic = mlp(&mut store, "critic", dim, h, 1, act, critic_init, &mut rng);
        let log_std = store.add("actor_log_std", Tensor::full([2], params.log_std_init));
        let opt = Adam::new(
            store.ids(),
            AdamConfig {
                lr: params.lr,
                eps: 1e-5,
                ..AdamConfig::default()
            },
        );
        Self {
            params: params.clone(),
            store,
            actor,
            critic,
            log_std,
            opt,
            rng,
            returns: vec![0.0; envs],
            reward_norm: RunningNorm::new(1, 10.0),
            total_steps,
            updates: 0,
        }
    }

    /// Actor means and values for `obs: [B, d]`, without gradients.
    fn evaluate(&self, obs: &Tensor) -> (Tensor, Vec<f32>) {
        let tape = Tape::inference(&self.store);
        let x = tape.constant(obs.clone());
        let mean = self.actor.forward(x).value();
        let values = self.critic.forward(x).value().into_vec();
        (mean, values)
    }

    /// σ of each action dimension, `exp` of the state-independent log-std.
    fn std(&self) -> [f32; 2] {
        let log_std = self.store.get(self.log_std).data();
        [log_std[0].exp(), log_std[1].exp()]
    }

    /// Actions `a = μ + σε` for each row of the means `[n, 2]`, and their log-probabilities
    /// `ln π(a|s) = Σ_j (−ε_j²/2 − ln σ_j − ln √(2π))`, known from ε without a second pass.
    fn sample(&mut self, mean: &Tensor) -> (Vec<[f32; 2]>, Vec<f32>) {
        let std = self.std();
        mean.data()
            .chunks_exact(2)
            .map(|m| {
                let eps = [0, 1].map(|_| nn::standard_normal(&mut self.rng));
                let logp = (0..2)
                    .map(|j| -0.5 * eps[j] * eps[j] - std[j].ln() - HALF_LN_2PI)
                    .sum::<f32>();
                ([0, 1].map(|j| m[j] + std[j] * eps[j]), logp)
            })
            .unzip()
    }

    /// `T` steps of every environment with sampled actions.
    fn collect(&mut self, collector: &mut Collector) -> Result<Rollout, MfError> {
        let (t_len, n, d) = (self.params.rollout, collector.len(), collector.dim());
        let mut r = Rollout {
            obs: Vec::with_capacity((t_len + 1) * n * d),
            actions: Vec::with_capacity(t_len * n * 2),
            logp: Vec::with_capacity(t_len * n),
            values: Vec::with_capacity((t_len + 1) * n),
            rewards: Vec::with_capacity(t_len * n),
            dones: Vec::with_capacity(t_len * n),
        };
        for _ in 0..t_len {
            let obs = collector.obs().clone();
            let (mean, values) = self.evaluate(&obs);
            let (actions, logp) = self.sample(&mean);
            let a = Tensor::from_vec(actions.iter().flatten().copied().collect(), [n, 2]);
            let step = collector.step(actions)?;
            let boot = if step.truncated.iter().any(|&t| t) {
                self.evaluate(&step.next_obs).1
            } else {
                vec![0.0; n]
            };
            for (i, boot) in boot.iter().enumerate() {
                let mut reward = step.rewards[i];
                if step.truncated[i] {
                    reward += self.params.gamma * boot;
                }
                r.rewards.push(self.scale_reward(
                    i,
                    reward,
                    step.terminated[i] || step.truncated[i],
                ));
                r.dones
                    .push(f32::from(u8::from(step.terminated[i] || step.truncated[i])));
            }
            r.obs.extend_from_slice(obs.data());
            r.actions.extend_from_slice(a.data());
            r.logp.extend(logp);
            r.values.extend(values);
        }
        let (_, last) = self.evaluate(collector.obs());
        r.values.extend(last);
        Ok(r)
    }

    /// CleanRL's `NormalizeReward`: divide by the running std of each environment's discounted
    /// return.
    fn scale_reward(&mut self, env: usize, reward: f32, done: bool) -> f32 {
        if !self.params.norm_reward {
            return reward;
        }
        self.returns[env] = self.returns[env] * f64::from(self.params.gamma) + f64::from(reward);
        self.reward_norm.update(&[self.returns[env] as f32]);
        if done {
            self.returns[env] = 0.0;
        }
        (reward / (self.reward_norm.var()[0] + 1e-8).sqrt() as f32).clamp(-10.0, 10.0)
    }

    /// Advantages and returns by GAE over a rollout of `n` environments.
    pub fn gae(
        rewards: &[f32],
        values: &[f32],
        dones: &[f32],
        n: usize,
        gamma: f32,
        lambda: f32,
    ) -> (Vec<f32>, Vec<f32>) {
        let t_len = rewards.len() / n;
        let mut adv = vec![0.0; t_len * n];
        let mut next_adv = vec![0.0f32; n];
        for t in (0..t_len).rev() {
            for (i, next) in next_adv.iter_mut().enumerate() {
                let k = t * n + i;
                let cont = 1.0 - dones[k];
                let delta = rewards[k] + gamma * cont * values[k + n] - values[k];
                *next = delta + gamma * lambda * cont * *next;
                adv[k] = *next;
            }
        }
        let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
        (adv, returns)
    }

    /// The loss terms of one minibatch and the gradient of their sum (the clipped surrogate,
    /// the value loss and the entropy bonus; see the module docs).
    ///
    /// # Errors
    /// [`MfError::Nn`] if the backward pass fails.
    pub fn losses(&self, mb: &Minibatch) -> Result<(Metrics, nn::Grads), MfError> {
        let p = &self.params;
        let b = mb.adv.len();
        let adv = if p.norm_adv {
            standardise(&mb.adv)
        } else {
            mb.adv.clone()
        };
        let tape = Tape::new(&self.store);
        let x = tape.constant(mb.obs.clone());
        let mean = self.actor.forward(x);
        let std = mean * 0.0 + tape.param(self.log_std).exp();
        let pi = nn::dist::Normal::new(mean, std);
        let logp = pi.log_prob(tape.constant(mb.actions.clone()));
        let log_ratio = logp - tape.constant(Tensor::from_slice(&mb.old_logp, [b]));
        let ratio = log_ratio.exp();
        let a = tape.constant(Tensor::from_vec(adv, [b]));
        // −min(ρÂ, clip(ρ)Â): pick the smaller of the two per sample.
        let surr = ratio * a;
        let surr_clipped = ratio.clamp(1.0 - p.clip, 1.0 + p.clip) * a;
        let lower = less_than(&surr.value(), &surr_clipped.value());
        let policy_loss = -surr.where_mask(&lower, surr_clipped).mean();
        let v = self.critic.forward(x).reshape([b]);
        let r = tape.constant(Tensor::from_slice(&mb.returns, [b]));
        let v_loss = if p.clip_value {
            let v_old = tape.constant(Tensor::from_slice(&mb.old_values, [b]));
            let v_clipped = v_old + (v - v_old).clamp(-p.clip, p.clip);
            let (e, ec) = ((v - r).square(), (v_clipped - r).square());
            let larger = less_than(&ec.value(), &e.value());
            e.where_mask(&larger, ec).mean() * 0.5
        } else {
            (v - r).square().mean() * 0.5
        };
        let entropy = pi.entropy().mean();
        let loss = policy_loss - entropy * p.ent_coef + v_loss * p.vf_coef;
        // CleanRL's diagnostics: KL estimate (ρ − 1) − ln ρ and the fraction of clipped ratios.
        let lr = log_ratio.value();
        let approx_kl = lr.data().iter().map(|&l| l.exp() - 1.0 - l).sum::<f32>() / b as f32;
        let clipped = lr
            .data()
            .iter()
            .filter(|l| (l.exp() - 1.0).abs() > p.clip)
            .count();
        let m = Metrics::from([
            ("loss".to_string(), f64::from(loss.item())),
            ("policy_loss".to_string(), f64::from(policy_loss.item())),
            ("value_loss".to_string(), f64::from(v_loss.item())),
            ("entropy".to_string(), f64::from(entropy.item())),
            ("approx_kl".to_string(), f64::from(approx_kl)),
            ("clipfrac".to_string(), clipped as f64 / b as f64),
        ]);
        Ok((m, tape.backward(loss)?))
    }

    /// One gradient step on a minibatch.
    fn update(&mut self, mb: &Minibatch) -> Result<Metrics, MfError> {
        let (mut m, mut grads) = self.losses(mb)?;
        let norm = clip_grad_norm(&mut grads, &self.store.ids(), self.params.max_grad_norm);
        m.insert("grad_norm".into(), f64::from(norm));
        let m = check_finite("ppo", m)?;
        self.opt.step(&mut self.store, &grads);
        Ok(m)
    }

    /// The parameters (for tests and exports).
    pub fn store_mut(&mut self) -> &mut ParamStore {
        &mut self.store
    }
}

/// A minibatch of a rollout.
#[derive(Clone, Debug)]
pub struct Minibatch {
    /// Inputs `[B, d]`.
    pub obs: Tensor,
    /// Actions taken `[B, 2]`.
    pub actions: Tensor,
    /// Their log-probabilities under the rollout's policy.
    pub old_logp: Vec<f32>,
    /// GAE advantages.
    pub adv: Vec<f32>,
    /// Returns `Â + V_old`.
    pub returns: Vec<f32>,
    /// The rollout's values.
    pub old_values: Vec<f32>,
}

/// `(x − mean) / (std + 1e-8)` with the unbiased std, as CleanRL's `adv.std()`.
fn standardise(x: &[f32]) -> Vec<f32> {
    let n = x.len() as f32;
    let mean = x.iter().sum::<f32>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / (n - 1.0).max(1.0);
    x.iter().map(|v| (v - mean) / (var.sqrt() + 1e-8)).collect()
}

/// 1 where `a < b`, else 0.
fn less_than(a: &Tensor, b: &Tensor) -> Tensor {
    a.zip_map(b, |x, y| f32::from(u8::from(x < y)))
}

/// Rows `idx` of a row-major `[*, w]` buffer.
fn rows(src: &[f32], idx: &[usize], w: usize) -> Tensor {
    let data = idx
        .iter()
        .flat_map(|&i| src[i * w..(i + 1) * w].iter().copied())
        .collect();
    Tensor::from_vec(data, [idx.len(), w])
}

run::impl_learner!(Ppo, store, [opt]);

impl Algorithm for Ppo {
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]> {
        let (mean, _) = self.evaluate(obs);
        match mode {
            ActMode::Mode => mean.data().chunks_exact(2).map(|m| [m[0], m[1]]).collect(),
            ActMode::Sample => self.sample(&mean).0,
        }
    }

    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError> {
        let p = self.params.clone();
        if p.anneal_lr {
            let frac = 1.0 - collector.steps() as f64 / self.total_steps.max(1) as f64;
            let lr = p.lr * frac.max(0.0) as f32;
            self.opt.groups.iter_mut().for_each(|g| g.lr = lr);
        }
        let n = collector.len();
        let d = collector.dim();
        let r = self.collect(collector)?;
        let (adv, ret) = Self::gae(&r.rewards, &r.values, &r.dones, n, p.gamma, p.gae_lambda);
        let total = adv.len();
        let mb = (total / p.minibatches).max(1);
        let mut order: Vec<usize> = (0..total).collect();
        let mut all = Vec::new();
        'epochs: for _ in 0..p.epochs {
            order.shuffle(&mut self.rng);
            for idx in order.chunks(mb) {
                let pick = |v: &[f32]| idx.iter().map(|&i| v[i]).collect::<Vec<f32>>();
                let m = self.update(&Minibatch {
                    obs: rows(&r.obs, idx, d),
                    actions: rows(&r.actions, idx, 2),
                    old_logp: pick(&r.logp),
                    adv: pick(&adv),
                    returns: pick(&ret),
                    old_values: pick(&r.values[..total]),
                })?;
                let kl = m["approx_kl"];
                all.push(m);
                if p.target_kl > 0.0 && kl > f64::from(p.target_kl) {
                    break 'epochs;
                }
            }
        }
        self.updates += 1;
        let mut m = mean_metrics(&all);
        let var_y = variance(&ret);
        let resid: Vec<f32> = ret.iter().zip(&r.values).map(|(y, v)| y - v).collect();
        // 1 − Var[R − V] / Var[R]: how much of the returns the critic predicts (0 for no spread).
        let ev = if var_y > 0.0 {
            1.0 - variance(&resid) / var_y
        } else {
            0.0
        };
        m.insert("explained_variance".into(), ev);
        m.insert("lr".into(), f64::from(self.opt.groups[0].lr));
        let std = self.std();
        m.insert("action_std_motor".into(), f64::from(std[0]));
        m.insert("action_std_steer".into(), f64::from(std[1]));
        Ok(m)
    }

    fn save(&self, dir: &Path) -> Result<(), MfError> {
        self.save_weights(dir)?;
        save_json(
            dir,
            "learner.json",
            &PpoState {
                rng: RngState::of(&self.rng),
                returns: self.returns.clone(),
                reward_norm: self.reward_norm.clone(),
                updates: self.updates,
            },
        )
    }

    fn load(&mut self, dir: &Path) -> Result<(), MfError> {
        self.load_weights(dir, true)?;
        let s: PpoState = load_json(dir, "learner.json")?;
        self.rng = s.rng.restore().map_err(MfError::Checkpoint)?;
        if s.returns.len() != self.returns.len() {
            return Err(MfError::Checkpoint(format!(
                "{}: {} environments, the config has {}",
                dir.display(),
                s.returns.len(),
                self.returns.len()
            )));
        }
        self.returns = s.returns;
        self.reward_norm = s.reward_norm;
        self.updates = s.updates;
        Ok(())
    }

    fn acting_groups(&self) -> &'static [&'static str] {
        // The mean and the learned standard deviation (sampled actions need it); the value
        // network only trains.
        &["actor", "actor_log_std"]
    }

    fn on_reset(&mut self) {
        self.returns.iter_mut().for_each(|r| *r = 0.0);
    }
}

/// Population variance in f64.
fn variance(x: &[f32]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    x.iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n
}
