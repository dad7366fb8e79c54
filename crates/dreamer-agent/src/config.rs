//! Every knob of a Dreamer run in one TOML file, with presets and `key=value` overrides.
//!
//! The defaults are the reference hyperparameters (DreamerV1 with racing_dreamer's overrides,
//! `docs/reference/algorithms.md` §2). Every preset and config file is an overlay on them:
//! `experiments/configs/paper.toml` sets nothing, `cpu.toml` (the laptop-sized default) and
//! `debug.toml` list only what they change. A file and its overrides are merged as TOML values
//! first and then read into [`DreamerConfig`] once, so an unknown key anywhere, in the file or in
//! `--set`, is an error that names it, and so is a derived key ([`DERIVED_KEYS`]). A run's
//! resolved `config.toml` ([`DreamerConfig::to_toml`]) spells out every value.

use racing_sim::EnvParams;
use rssm::RssmConfig;
use serde::{Deserialize, Serialize};

use crate::compute::ComputeChoice;
use crate::replay::Sampling;
use crate::AgentError;

mod heads;
mod toml_table;
mod validate;
pub use heads::{HeadsConfig, MeanRegScale, ReturnNorm, ScalarDist, TwoHotSpace};
use toml_table::{non_finite_key, parse_table, refuse_derived, strip_prefix};

/// The presets shipped in `experiments/configs/`, embedded so the binary works anywhere.
pub const PRESETS: [(&str, &str); 7] = [
    (
        "paper",
        include_str!("../../../experiments/configs/paper.toml"),
    ),
    ("cpu", include_str!("../../../experiments/configs/cpu.toml")),
    (
        "debug",
        include_str!("../../../experiments/configs/debug.toml"),
    ),
    (
        "dreamerv2",
        include_str!("../../../experiments/configs/dreamerv2.toml"),
    ),
    (
        "dreamerv2-cpu",
        include_str!("../../../experiments/configs/dreamerv2-cpu.toml"),
    ),
    (
        "dreamerv3",
        include_str!("../../../experiments/configs/dreamerv3.toml"),
    ),
    (
        "dreamerv3-cpu",
        include_str!("../../../experiments/configs/dreamerv3-cpu.toml"),
    ),
];

/// What the world model sees and reconstructs (the paper's three observation models).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObsKind {
    /// The normalised 1080-ray scan, identity encoder, Normal decoder over the rays.
    #[default]
    Lidar,
    /// The scan in (identity encoder); the 64 x 64 local occupancy grid reconstructed
    /// (Bernoulli, transposed-conv decoder).
    Lidaroccupancy,
    /// The Cartesian polar bar chart in and out (conv encoder, transposed-conv decoder).
    Polarbarchart,
}

impl ObsKind {
    /// The name used in configs and tables.
    pub fn name(self) -> &'static str {
        match self {
            ObsKind::Lidar => "lidar",
            ObsKind::Lidaroccupancy => "lidaroccupancy",
            ObsKind::Polarbarchart => "polarbarchart",
        }
    }
}

/// Networks around the RSSM.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// The observation model. Default `"lidar"`.
    pub obs: ObsKind,
    /// Side of the polar bar chart and occupancy images (px). Only 64 is supported: the conv
    /// stacks are DreamerV1's (four stride-2 layers, 64 → 2 → 64). Default 64.
    pub image_size: usize,
    /// Channel depth `d` of the chart encoder and decoder (`d, 2d, 4d, 8d`). Default 32.
    pub cnn_depth: usize,
    /// Channel depth of the occupancy decoder (racing_dreamer: 8). Default 8.
    pub occupancy_depth: usize,
    /// Hidden widths of the LiDAR decoder (racing_dreamer: 256 linear, 512 ReLU). Default [256, 512].
    pub lidar_decoder: Vec<usize>,
    /// Width of the reward, discount, value and actor MLPs. Default 400.
    pub units: usize,
    /// Hidden layers of the reward head. Default 2.
    pub reward_layers: usize,
    /// Hidden layers of the discount head. Default 3.
    pub pcont_layers: usize,
    /// Hidden layers of the value head. Default 3.
    pub value_layers: usize,
    /// Hidden layers of the actor. Default 4.
    pub actor_layers: usize,
    /// Learn the discount (pcont) head. Default true (racing_dreamer).
    pub pcont: bool,
    /// Weight of the discount log-likelihood. Default 10.
    pub pcont_scale: f32,
    /// Actor std at zero pre-activation. Default 5.
    pub actor_init_std: f32,
    /// Floor of the actor std. Default 1e-4.
    pub actor_min_std: f32,
    /// Actor means are `s·tanh(μ/s)` with this `s` (tanh-Normal). Default 5.
    pub actor_mean_scale: f32,
    /// The actor's distribution ([`crate::actor`]): `"tanh_normal"` (DreamerV1, the default)
    /// or `"bounded_normal"` (DreamerV3: `N(tanh μ, (max − min)·sigmoid(x + 2) + min)` with
    /// `model.actor_min_std` and `model.actor_max_std`; the release uses 0.1 and 1).
    pub actor_dist: crate::ActorDist,
    /// Ceiling of the bounded Normal's std. Default 1.
    pub actor_max_std: f32,
    /// The motor command range the actor's `[-1, 1]` maps to, linearly. Default [0.005, 1]
    /// (racing_dreamer: the agent never brakes, so standing still is not an action it can learn).
    pub motor_range: [f32; 2],
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            obs: ObsKind::Lidar,
            image_size: 64,
            cnn_depth: 32,
            occupancy_depth: 8,
            lidar_decoder: vec![256, 512],
            units: 400,
            reward_layers: 2,
            pcont_layers: 3,
            value_layers: 3,
            actor_layers: 4,
            pcont: true,
            pcont_scale: 10.0,
            actor_init_std: 5.0,
            actor_min_std: 1e-4,
            actor_mean_scale: 5.0,
            actor_dist: crate::ActorDist::TanhNormal,
            actor_max_std: 1.0,
            motor_range: [0.005, 1.0],
        }
    }
}

/// Which driver fills the replay before learning starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrefillPolicy {
    /// Follow-the-gap with the exploration noise (racing_dreamer).
    #[default]
    FollowTheGap,
    /// Uniform random actions (DreamerV1).
    Random,
}

/// The training schedule and the optimisers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Total environment (agent) steps. Default 5,000,000.
    pub steps: u64,
    /// Agent steps collected by the prefill driver before learning. Default 5000.
    pub prefill: u64,
    /// The prefill driver. Default follow-the-gap.
    pub prefill_policy: PrefillPolicy,
    /// Gradient updates right after prefill. Default 100.
    pub pretrain: u64,
    /// Sequences per batch. Default 50.
    pub batch: usize,
    /// Steps per sequence. Default 50.
    pub length: usize,
    /// Agent steps between training rounds. Default 1000.
    pub train_every: u64,
    /// Gradient updates per training round. Default 100.
    pub train_steps: u64,
    /// Imagination horizon. Default 15.
    pub horizon: usize,
    /// At most this many imagination starts per update: a random subset (the run's generator)
    /// of the batch's non-terminal posterior states. Default 0 (all of them, as DreamerV1).
    pub imag_starts: usize,
    /// How sequences are drawn from the replay: `"balanced"` (episode ends pinned, short
    /// crashes padded with absorbing steps) or `"uniform"` (every window alike). Default balanced.
    pub sampling: Sampling,
    /// Updates at the start of the run during which only the world model learns (the actor and
    /// value wait for a model worth imagining in; the prefill's pretraining counts). Default 0.
    pub behavior_warmup: u64,
    /// Weight `η` of the actor's entropy bonus `η·H[π]` (DreamerV2). Default 0 (DreamerV1).
    pub actor_entropy: f32,
    /// Weight `c` of the penalty `c·mean(μ²)` on the actor's pre-tanh means over the imagined
    /// states. Default 0 (DreamerV1).
    pub actor_mean_reg: f32,
    /// Whether that penalty is divided by the return scale under percentile normalisation
    /// ([`MeanRegScale`]). Default `fixed`; the DreamerV3 presets have no penalty.
    pub actor_mean_reg_scale: MeanRegScale,
    /// Rewards are multiplied by this before the world model sees them (the reward head is a
    /// unit-variance Normal; returns in the logs are in the simulator's units). Default 1.
    pub reward_scale: f32,
    /// Value updates between moves of the slow critic towards the value network; 0 = no slow
    /// critic, the λ-returns bootstrap from the value being trained (DreamerV1). DreamerV2: 100
    /// (with fraction 1, a hard copy); DreamerV3: 1 (with fraction 0.02). Default 0.
    pub slow_value_every: u64,
    /// The fraction of the way the slow critic moves each time (1 = copy). Default 1.
    pub slow_value_fraction: f32,
    /// Whether the λ-returns bootstrap from the slow critic (DreamerV2) instead of the value
    /// being trained (DreamerV3). Default true.
    pub slow_value_bootstrap: bool,
    /// Weight of the critic's regulariser towards the slow critic's prediction, the value loss
    /// on the slow critic's mean as target (DreamerV3: 1). Default 0.
    pub slow_value_reg: f32,
    /// The scaling of the λ-returns that drive the actor. Default `none`; DreamerV3
    /// `percentile`.
    pub return_norm: ReturnNorm,
    /// Decay of the percentile EMAs. Default 0.99 (DreamerV3).
    pub return_norm_decay: f32,
    /// The smallest divisor of the percentile normalisation. Default 1 (DreamerV3).
    pub return_norm_limit: f32,
    /// Discount γ (the constant one, and the pcont target's scale). Default 0.99.
    pub gamma: f32,
    /// λ of the λ-return. Default 0.95.
    pub lambda: f32,
    /// World-model learning rate. Default 6e-4.
    pub model_lr: f32,
    /// Actor learning rate. Default 8e-5.
    pub actor_lr: f32,
    /// Value learning rate. Default 8e-5.
    pub value_lr: f32,
    /// Adam ε. Default 1e-7 (Keras).
    pub adam_eps: f32,
    /// Global-norm gradient clip of each optimiser. Default 1.0 (racing_dreamer; DreamerV1 100).
    pub grad_clip: f32,
    /// The world model's Adam ε where it differs from `adam_eps` (DreamerV3: 1e-8, against 1e-5
    /// for actor and critic). Default unset: `adam_eps`.
    pub model_adam_eps: Option<f32>,
    /// The world model's gradient clip where it differs from `grad_clip` (DreamerV3: 1000,
    /// against 100 for actor and critic). Default unset: `grad_clip`.
    pub model_grad_clip: Option<f32>,
    /// Std of the Gaussian noise added to training actions. Default 0.3.
    pub expl_noise: f32,
    /// Replay capacity in agent steps; the oldest episodes go first. Default 2,000,000.
    pub replay_capacity: u64,
    /// Arithmetic of the matrix products: `"auto"` (bf16 on AMX where the CPU has it, else
    /// f32), `"f32"` or `"bf16"`. Default auto (measured in docs/nn.md).
    pub compute: ComputeChoice,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            steps: 5_000_000,
            prefill: 5000,
            prefill_policy: PrefillPolicy::FollowTheGap,
            pretrain: 100,
            batch: 50,
            length: 50,
            train_every: 1000,
            train_steps: 100,
            horizon: 15,
            imag_starts: 0,
            sampling: Sampling::Balanced,
            reward_scale: 1.0,
            actor_entropy: 0.0,
            actor_mean_reg: 0.0,
            actor_mean_reg_scale: MeanRegScale::Fixed,
            behavior_warmup: 0,
            slow_value_every: 0,
            slow_value_fraction: 1.0,
            slow_value_bootstrap: true,
            slow_value_reg: 0.0,
            return_norm: ReturnNorm::None,
            return_norm_decay: 0.99,
            return_norm_limit: 1.0,
            gamma: 0.99,
            lambda: 0.95,
            model_lr: 6e-4,
            actor_lr: 8e-5,
            value_lr: 8e-5,
            adam_eps: 1e-7,
            grad_clip: 1.0,
            model_adam_eps: None,
            model_grad_clip: None,
            expl_noise: 0.3,
            replay_capacity: 2_000_000,
            compute: ComputeChoice::Auto,
        }
    }
}

/// How the agent acts when evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EvalAction {
    /// `tanh` of the actor's mean, filtering with the posterior mean (deterministic).
    #[default]
    #[serde(rename = "mean")]
    Mean,
    /// DreamerV1's: a sampled posterior latent and the most likely of 100 actor samples (the
    /// tanh-Normal's density, change of variables included).
    #[serde(rename = "best_of_100")]
    BestOf100,
    /// The two modes' halves crossed, to tell which half makes them differ: `tanh` of the
    /// actor's mean on a sampled posterior latent.
    #[serde(rename = "mean_sampled_latent")]
    MeanSampledLatent,
    /// The most likely of 100 actor samples on the posterior mean latent.
    #[serde(rename = "best_of_100_mean_latent")]
    BestOf100MeanLatent,
}

impl EvalAction {
    /// Every mode, in the order `dreamer eval --action all` runs them.
    pub const ALL: [EvalAction; 4] = [
        EvalAction::BestOf100,
        EvalAction::Mean,
        EvalAction::MeanSampledLatent,
        EvalAction::BestOf100MeanLatent,
    ];

    /// The name used in configs and file names.
    pub fn name(self) -> &'static str {
        match self {
            EvalAction::Mean => "mean",
            EvalAction::BestOf100 => "best_of_100",
            EvalAction::MeanSampledLatent => "mean_sampled_latent",
            EvalAction::BestOf100MeanLatent => "best_of_100_mean_latent",
        }
    }

    /// The mode of that name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether the posterior filters with its most likely latent (else a sample).
    pub fn mean_latent(self) -> bool {
        matches!(self, EvalAction::Mean | EvalAction::BestOf100MeanLatent)
    }

    /// Whether the action is the most likely of 100 actor samples (else `tanh` of the mean).
    pub fn best_of_100(self) -> bool {
        matches!(
            self,
            EvalAction::BestOf100 | EvalAction::BestOf100MeanLatent
        )
    }
}

/// Evaluation and checkpoints during training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleConfig {
    /// Agent steps between evaluations (taken at the next episode end). Default 10,000.
    pub eval_every: u64,
    /// Episodes per evaluation (grid start, 40 s, mode action). Default 5.
    pub eval_episodes: usize,
    /// How evaluations act: the first mode's results go to `eval.jsonl` (the curve, the peak),
    /// each further mode's to `eval_<mode>.jsonl`, on the same weights. Default
    /// `["best_of_100", "mean"]` (DreamerV1's first).
    pub eval_actions: Vec<EvalAction>,
    /// Agent steps between checkpoints (taken at the next episode end). Default 50,000.
    pub checkpoint_every: u64,
    /// Checkpoints kept (oldest removed first). Default 2.
    pub keep_checkpoints: usize,
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        ScheduleConfig {
            eval_every: 10_000,
            eval_episodes: 5,
            eval_actions: vec![EvalAction::BestOf100, EvalAction::Mean],
            checkpoint_every: 50_000,
            keep_checkpoints: 2,
        }
    }
}

/// A whole run's settings: `[env]`, `[model]`, `[heads]`, `[rssm]`, `[train]`, `[schedule]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DreamerConfig {
    /// The simulator (racing-sim's [`EnvParams`]).
    pub env: EnvParams,
    /// The networks around the RSSM.
    pub model: ModelConfig,
    /// What the heads predict and how they are built.
    pub heads: HeadsConfig,
    /// The RSSM (`embed` and `action` are derived from `[model]` when built: [`DERIVED_KEYS`]).
    pub rssm: RssmConfig,
    /// Schedule and optimisers.
    pub train: TrainConfig,
    /// Evaluation and checkpoints.
    pub schedule: ScheduleConfig,
}

impl DreamerConfig {
    /// A preset by name ([`PRESETS`]: `paper`, `cpu`, `debug`, `dreamerv2(-cpu)`, `dreamerv3(-cpu)`) or a
    /// TOML file by path, with `overrides`
    /// (`section.key=value`, the value in TOML syntax; a bare word is read as a string).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the file, the unknown preset, the malformed override or the
    /// unknown/invalid key.
    pub fn load(source: &str, overrides: &[String]) -> Result<Self, AgentError> {
        Self::load_stack(&[source.to_string()], overrides)
    }

    /// Presets or files applied in order (`["dreamerv3", "cpu"]`), each after the sources its
    /// `base` key names ([`run::preset`]), then `overrides`. A derived key ([`DERIVED_KEYS`]) in
    /// a source or an override is an error that names it.
    ///
    /// # Errors
    /// As [`DreamerConfig::load`].
    pub fn load_stack(sources: &[String], overrides: &[String]) -> Result<Self, AgentError> {
        refuse_derived_overrides(overrides)?;
        let resolved = run::preset::resolve(&PRESETS, sources, overrides)?;
        refuse_derived(&resolved.table, &resolved.origin)?;
        Self::from_table(resolved.table, &resolved.origin)
    }

    /// Parses `text` (from `origin`, for messages; its `base` sources applied beneath it) and
    /// applies `overrides`. A derived key ([`DERIVED_KEYS`]) in the text or an override is an
    /// error that names it.
    ///
    /// # Errors
    /// As [`DreamerConfig::load`].
    pub fn from_toml(text: &str, origin: &str, overrides: &[String]) -> Result<Self, AgentError> {
        refuse_derived_overrides(overrides)?;
        let mut table = run::preset::resolve_text(&PRESETS, text, origin, None)?;
        refuse_derived(&table, origin)?;
        run::preset::apply_overrides(&mut table, overrides)?;
        if overrides.is_empty() {
            Self::from_table(table, origin)
        } else {
            Self::from_table(
                table,
                &format!("{origin} with --set {}", overrides.join(" ")),
            )
        }
    }

    /// Reads a resolved config (a run's or a checkpoint's `config.toml`, written by
    /// [`DreamerConfig::to_toml`]). Derived keys are dropped instead of refused: configs
    /// resolved before they became errors record `rssm.embed = 1080` and `rssm.action = 2`,
    /// the [`RssmConfig`] defaults, which the model never read (it derives both when built).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming `origin` and the problem.
    pub fn from_resolved_toml(text: &str, origin: &str) -> Result<Self, AgentError> {
        let mut table = parse_table(text, origin)?;
        racing_sim::legacy::upgrade_resolved_env(&mut table);
        for key in DERIVED_KEYS {
            let (section, name) = key.split_once('.').expect("a dotted key");
            if let Some(toml::Value::Table(t)) = table.get_mut(section) {
                t.remove(name);
            }
        }
        Self::from_table(table, origin)
    }

    fn from_table(table: toml::Table, origin: &str) -> Result<Self, AgentError> {
        let config: DreamerConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| AgentError::Config(format!("{origin}: {e}")))?;
        config
            .validate()
            .map_err(|e| AgentError::Config(format!("{origin}: {}", strip_prefix(&e))))?;
        Ok(config)
    }

    /// The resolved config as TOML (saved as `config.toml` in the run directory), without the
    /// derived keys.
    pub fn to_toml(&self) -> String {
        let mut table = toml::Table::try_from(self).expect("a config always serialises");
        for key in DERIVED_KEYS {
            let (section, name) = key.split_once('.').expect("a dotted key");
            if let Some(toml::Value::Table(t)) = table.get_mut(section) {
                t.remove(name);
            }
        }
        toml::to_string(&table).expect("a config always serialises")
    }
}

/// Refuses an override that sets a derived key, naming the override.
fn refuse_derived_overrides(overrides: &[String]) -> Result<(), AgentError> {
    for o in overrides {
        let mut one = toml::Table::new();
        run::preset::apply_overrides(&mut one, std::slice::from_ref(o))?;
        refuse_derived(&one, &format!("override `{o}`"))?;
    }
    Ok(())
}

/// Keys whose value the model derives when it is built; setting one is an error.
pub const DERIVED_KEYS: [&str; 2] = ["rssm.embed", "rssm.action"];
