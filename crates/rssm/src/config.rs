//! The RSSM's settings, with DreamerV1's values as defaults.

use divergence::{DivergenceConfig, DivergenceKind};
use ls3c::{CellKind, Ls3cBias, Transition};
use serde::{Deserialize, Serialize};

/// The family of the stochastic latent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum LatentKind {
    /// A diagonal Gaussian with `std = softplus(·) + min_std` (DreamerV1). DreamerV2/V3's
    /// categorical latents (32×32 classes, unimix) will be a second variant.
    #[default]
    Gaussian,
}

/// Settings of an [`crate::Rssm`]. Every field has DreamerV1's value as default
/// (`docs/reference/algorithms.md` §1–2), with the racing embed of the raw 1080-beam LiDAR scan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RssmConfig {
    /// Stochastic state size `S`. Default 30.
    pub stoch: usize,
    /// Deterministic (cell) state size `D`. Default 200.
    pub deter: usize,
    /// Hidden width `H` of img1/img2/obs1 and the cell input. Default 200 (DreamerV1 builds
    /// `RSSM(stoch, deter, deter)`).
    pub hidden: usize,
    /// Action dimension `A`. Default 2 (motor, steering).
    pub action: usize,
    /// Embedding size `E` fed to the posterior. Default 1080 (the identity LiDAR encoder).
    pub embed: usize,
    /// The recurrent cell, `"gru"` or `"ls3c"`. Default `"gru"`.
    pub cell: CellKind,
    /// LS3C only: the structure of `A`. Default `"diagonal"`.
    pub ls3c_transition: Transition,
    /// LS3C only: the bias vectors. Default `"gate"`.
    pub ls3c_bias: Ls3cBias,
    /// The prior/posterior divergence, `"kl"`, `"hellinger"`, `"dcd"` or `"w2_squared"`.
    /// Default `"kl"`.
    pub divergence: DivergenceKind,
    /// Free nats applied to the batch-mean divergence. Default `None`: 3 for KL, 0 otherwise.
    pub free_nats: Option<f32>,
    /// KL balancing weight `α` (DreamerV2 uses 0.8). Default `None` (DreamerV1).
    pub kl_balance: Option<f32>,
    /// Scale `β` of the divergence term. Default 1.
    pub kl_scale: f32,
    /// The latent family. Default Gaussian.
    pub latent: LatentKind,
    /// Added to the softplus of the std head. Default 0.1.
    pub min_std: f32,
    /// Whether the cell runs its fused op (`false`: the composed reference). Default true.
    pub fused: bool,
}

impl Default for RssmConfig {
    fn default() -> Self {
        RssmConfig {
            stoch: 30,
            deter: 200,
            hidden: 200,
            action: 2,
            embed: 1080,
            cell: CellKind::Gru,
            ls3c_transition: Transition::Diagonal,
            ls3c_bias: Ls3cBias::Gate,
            divergence: DivergenceKind::Kl,
            free_nats: None,
            kl_balance: None,
            kl_scale: 1.0,
            latent: LatentKind::Gaussian,
            min_std: 0.1,
            fused: true,
        }
    }
}

impl RssmConfig {
    /// The divergence settings.
    pub fn divergence_config(&self) -> DivergenceConfig {
        DivergenceConfig {
            kind: self.divergence,
            free: self.free_nats,
            balance: self.kl_balance,
            scale: self.kl_scale,
        }
    }
}
