//! The hyperparameters of the four learners, one `Params: Default` each, whose field docs give
//! the defaults (the references' values, `docs/reference/algorithms.md` §7-10) and the units.
//! They are the `[ppo]`, `[sac]`, `[d4pg]` and `[mpo]` tables of a run's config.

use serde::{Deserialize, Serialize};

use crate::config::{at_least_one, positive, unit_interval};
use crate::nets::Act;

/// PPO's hyperparameters. Defaults: CleanRL's, with its 2048-step rollout split over the 8
/// environments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoParams {
    /// Adam learning rate. Default 3e-4.
    pub lr: f32,
    /// Anneal the learning rate linearly to 0 over `run.steps`. Default true.
    pub anneal_lr: bool,
    /// Agent steps per environment per rollout. Default 256 (× 8 envs = CleanRL's 2048).
    pub rollout: usize,
    /// Minibatches per epoch. Default 32.
    pub minibatches: usize,
    /// Epochs over each rollout. Default 10.
    pub epochs: usize,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// GAE λ. Default 0.95.
    pub gae_lambda: f32,
    /// Clip ε of the ratio (and of the value). Default 0.2.
    pub clip: f32,
    /// Clip the value loss too. Default true (CleanRL; SB3 has it off).
    pub clip_value: bool,
    /// Entropy bonus c_e. Default 0.
    pub ent_coef: f32,
    /// Value loss weight c_v. Default 0.5.
    pub vf_coef: f32,
    /// Global gradient-norm clip. Default 0.5.
    pub max_grad_norm: f32,
    /// Stop an update's epochs once the approximate KL exceeds this; 0 = never. Default 0.
    pub target_kl: f32,
    /// Standardise advantages per minibatch. Default true.
    pub norm_adv: bool,
    /// Divide rewards by the running standard deviation of the discounted return, clipped to
    /// ±10 (CleanRL's `NormalizeReward`). Default true.
    pub norm_reward: bool,
    /// Hidden widths of the actor and of the critic. Default [64, 64].
    pub hidden: Vec<usize>,
    /// Hidden activation. Default tanh.
    pub activation: Act,
    /// Initial log standard deviation of the actions. Default 0.
    pub log_std_init: f32,
}

impl Default for PpoParams {
    fn default() -> Self {
        Self {
            lr: 3e-4,
            anneal_lr: true,
            rollout: 256,
            minibatches: 32,
            epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip: 0.2,
            clip_value: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: 0.0,
            norm_adv: true,
            norm_reward: true,
            hidden: vec![64, 64],
            activation: Act::Tanh,
            log_std_init: 0.0,
        }
    }
}

impl PpoParams {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self) -> Result<(), String> {
        positive(&[
            ("ppo.lr", self.lr),
            ("ppo.clip", self.clip),
            ("ppo.max_grad_norm", self.max_grad_norm),
            ("ppo.vf_coef", self.vf_coef),
        ])?;
        unit_interval(&[
            ("ppo.gamma", self.gamma),
            ("ppo.gae_lambda", self.gae_lambda),
        ])?;
        at_least_one(&[
            ("ppo.rollout", self.rollout),
            ("ppo.minibatches", self.minibatches),
            ("ppo.epochs", self.epochs),
        ])?;
        if !(self.ent_coef >= 0.0 && self.target_kl >= 0.0) {
            return Err("ppo.ent_coef / ppo.target_kl: must not be negative".into());
        }
        if self.hidden.contains(&0) {
            return Err("ppo.hidden: widths must be at least 1".into());
        }
        Ok(())
    }
}

/// SAC's hyperparameters. Defaults: CleanRL's `sac_continuous_action.py`, with racing_dreamer's
/// replay size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacParams {
    /// Actor learning rate. Default 3e-4.
    pub policy_lr: f32,
    /// Critic learning rate. Default 1e-3.
    pub q_lr: f32,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// Polyak rate τ of the target critics. Default 0.005.
    pub tau: f32,
    /// Batch size. Default 256.
    pub batch: usize,
    /// Replay capacity (transitions). Default 500,000 (racing_dreamer).
    pub buffer: usize,
    /// Agent steps of uniformly random actions before learning starts. Default 5,000.
    pub learning_starts: u64,
    /// Gradient updates per environment step (summed over the environments: with 8 envs and
    /// 1.0, 8 updates per VecEnv step). Default 1.
    pub updates_per_step: f32,
    /// Actor (and temperature) update every this many critic updates, done that many times to
    /// compensate (CleanRL's delayed policy update). Default 2.
    pub policy_frequency: usize,
    /// Learn the temperature α towards `target_entropy`. Default true.
    pub autotune: bool,
    /// α when not autotuned, and its initial value when autotuned. Default 0.2 (CleanRL's fixed
    /// α; CleanRL's learned α starts at 1 instead).
    pub alpha: f32,
    /// Target entropy; default −|A| = −2.
    pub target_entropy: f32,
    /// Hidden widths of actor and critics. Default [256, 256].
    pub hidden: Vec<usize>,
    /// Hidden activation. Default relu.
    pub activation: Act,
}

impl Default for SacParams {
    fn default() -> Self {
        Self {
            policy_lr: 3e-4,
            q_lr: 1e-3,
            gamma: 0.99,
            tau: 0.005,
            batch: 256,
            buffer: 500_000,
            learning_starts: 5_000,
            updates_per_step: 1.0,
            policy_frequency: 2,
            autotune: true,
            alpha: 0.2,
            target_entropy: -2.0,
            hidden: vec![256, 256],
            activation: Act::Relu,
        }
    }
}

impl SacParams {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self) -> Result<(), String> {
        positive(&[
            ("sac.policy_lr", self.policy_lr),
            ("sac.q_lr", self.q_lr),
            ("sac.tau", self.tau),
            ("sac.alpha", self.alpha),
            ("sac.updates_per_step", self.updates_per_step),
        ])?;
        unit_interval(&[("sac.gamma", self.gamma), ("sac.tau", self.tau)])?;
        at_least_one(&[
            ("sac.batch", self.batch),
            ("sac.buffer", self.buffer),
            ("sac.policy_frequency", self.policy_frequency),
        ])?;
        if self.hidden.contains(&0) {
            return Err("sac.hidden: widths must be at least 1".into());
        }
        Ok(())
    }
}

/// D4PG's hyperparameters. Defaults: acme's `agents/tf/d4pg`, with racing_dreamer's support
/// (±100) and network sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct D4pgParams {
    /// Actor learning rate. Default 1e-4.
    pub policy_lr: f32,
    /// Critic learning rate. Default 1e-4.
    pub critic_lr: f32,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// n of the n-step returns. Default 5.
    pub n_step: usize,
    /// Exploration noise σ. Default 0.3.
    pub sigma: f32,
    /// Batch size. Default 256.
    pub batch: usize,
    /// Replay capacity. Default 500,000 (racing_dreamer).
    pub buffer: usize,
    /// Agent steps, and transitions in the replay, before learning starts (with uniformly random
    /// actions until then). Default 1,000.
    pub min_replay: u64,
    /// Gradient updates per environment step (acme's samples-per-insert 32 at batch 256 is
    /// 0.125). Default 0.125.
    pub updates_per_step: f32,
    /// Updates between hard copies into the targets. Default 100.
    pub target_update_period: u64,
    /// Atoms of the value distribution. Default 51.
    pub atoms: usize,
    /// Lower end of its support. Default −100.
    pub vmin: f32,
    /// Upper end of its support. Default 100.
    pub vmax: f32,
    /// Global gradient-norm clip of both networks (acme's `clipping`). Default 40.
    pub grad_clip: f32,
    /// Hidden widths of the actor. Default [400, 400, 400, 400].
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the critic. Default [400, 400, 400].
    pub critic_hidden: Vec<usize>,
}

impl Default for D4pgParams {
    fn default() -> Self {
        Self {
            policy_lr: 1e-4,
            critic_lr: 1e-4,
            gamma: 0.99,
            n_step: 5,
            sigma: 0.3,
            batch: 256,
            buffer: 500_000,
            min_replay: 1_000,
            updates_per_step: 0.125,
            target_update_period: 100,
            atoms: 51,
            vmin: -100.0,
            vmax: 100.0,
            grad_clip: 40.0,
            policy_hidden: vec![400; 4],
            critic_hidden: vec![400; 3],
        }
    }
}

impl D4pgParams {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self) -> Result<(), String> {
        positive(&[
            ("d4pg.policy_lr", self.policy_lr),
            ("d4pg.critic_lr", self.critic_lr),
            ("d4pg.sigma", self.sigma),
            ("d4pg.updates_per_step", self.updates_per_step),
            ("d4pg.grad_clip", self.grad_clip),
        ])?;
        unit_interval(&[("d4pg.gamma", self.gamma)])?;
        at_least_one(&[
            ("d4pg.n_step", self.n_step),
            ("d4pg.batch", self.batch),
            ("d4pg.buffer", self.buffer),
            (
                "d4pg.target_update_period",
                self.target_update_period as usize,
            ),
        ])?;
        if self.atoms < 2 || self.vmin.partial_cmp(&self.vmax) != Some(std::cmp::Ordering::Less) {
            return Err("d4pg.atoms / vmin / vmax: need at least 2 atoms and vmin < vmax".into());
        }
        if self.policy_hidden.contains(&0) || self.critic_hidden.contains(&0) {
            return Err("d4pg.*_hidden: widths must be at least 1".into());
        }
        Ok(())
    }
}

/// MPO's hyperparameters. Defaults: acme's `agents/tf/mpo`, with racing_dreamer's network sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpoParams {
    /// Actor learning rate. Default 1e-4.
    pub policy_lr: f32,
    /// Critic learning rate. Default 1e-4.
    pub critic_lr: f32,
    /// Learning rate of the dual variables. Default 1e-2.
    pub dual_lr: f32,
    /// Discount γ. Default 0.99.
    pub gamma: f32,
    /// n of the n-step returns. Default 5.
    pub n_step: usize,
    /// E-step KL bound ε. Default 0.1.
    pub epsilon: f32,
    /// M-step KL bound of the mean, per action dimension. Default 1e-3.
    pub epsilon_mean: f32,
    /// M-step KL bound of the standard deviation, per action dimension. Default 1e-6.
    pub epsilon_std: f32,
    /// KL bound of the action penalisation objective (0 = off). Default 1e-3.
    pub epsilon_penalty: f32,
    /// Initial θ of the temperatures η = softplus(θ) + 1e-8 (E-step and penalty). Default 1.
    pub init_log_temperature: f32,
    /// Initial θ of the mean multipliers α_μ = softplus(θ) + 1e-8. Default 1.
    pub init_log_alpha_mean: f32,
    /// Initial θ of the standard-deviation multipliers α_σ. Default 10.
    pub init_log_alpha_std: f32,
    /// Initial standard deviation of the policy: σ = softplus(x)·init_std/ln 2 + min_std, so a
    /// zero pre-activation gives `init_std` (acme's `MultivariateNormalDiagHead`). Default 0.3.
    pub init_std: f32,
    /// Floor of the policy's standard deviation. Default 1e-6.
    pub min_std: f32,
    /// Actions sampled per state in the E-step. Default 20.
    pub samples: usize,
    /// Batch size. Default 256.
    pub batch: usize,
    /// Replay capacity. Default 500,000.
    pub buffer: usize,
    /// Transitions in the replay before learning starts. Default 1,000.
    pub min_replay: u64,
    /// Gradient updates per agent step (acme: 32 samples per insert at batch 256). Default 0.125.
    pub updates_per_step: f32,
    /// Updates between hard copies into the target policy and critic. Default 100.
    pub target_update_period: u64,
    /// Global gradient-norm clip. Default 40.
    pub grad_clip: f32,
    /// Hidden widths of the actor. Default [400, 400, 400, 400].
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the critic. Default [400, 400, 400].
    pub critic_hidden: Vec<usize>,
}

impl Default for MpoParams {
    fn default() -> Self {
        Self {
            policy_lr: 1e-4,
            critic_lr: 1e-4,
            dual_lr: 1e-2,
            gamma: 0.99,
            n_step: 5,
            epsilon: 0.1,
            epsilon_mean: 1e-3,
            epsilon_std: 1e-6,
            epsilon_penalty: 1e-3,
            init_log_temperature: 1.0,
            init_log_alpha_mean: 1.0,
            init_log_alpha_std: 10.0,
            init_std: 0.3,
            min_std: 1e-6,
            samples: 20,
            batch: 256,
            buffer: 500_000,
            min_replay: 1_000,
            updates_per_step: 0.125,
            target_update_period: 100,
            grad_clip: 40.0,
            policy_hidden: vec![400; 4],
            critic_hidden: vec![400; 3],
        }
    }
}

impl MpoParams {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self) -> Result<(), String> {
        positive(&[
            ("mpo.policy_lr", self.policy_lr),
            ("mpo.critic_lr", self.critic_lr),
            ("mpo.dual_lr", self.dual_lr),
            ("mpo.epsilon", self.epsilon),
            ("mpo.epsilon_mean", self.epsilon_mean),
            ("mpo.epsilon_std", self.epsilon_std),
            ("mpo.updates_per_step", self.updates_per_step),
            ("mpo.grad_clip", self.grad_clip),
            ("mpo.init_std", self.init_std),
            ("mpo.min_std", self.min_std),
        ])?;
        unit_interval(&[("mpo.gamma", self.gamma)])?;
        if !(self.epsilon_penalty.is_finite() && self.epsilon_penalty >= 0.0) {
            return Err("mpo.epsilon_penalty: must not be negative".into());
        }
        at_least_one(&[
            ("mpo.n_step", self.n_step),
            ("mpo.samples", self.samples),
            ("mpo.batch", self.batch),
            ("mpo.buffer", self.buffer),
            (
                "mpo.target_update_period",
                self.target_update_period as usize,
            ),
        ])?;
        if self.policy_hidden.contains(&0) || self.critic_hidden.contains(&0) {
            return Err("mpo.*_hidden: widths must be at least 1".into());
        }
        Ok(())
    }
}
