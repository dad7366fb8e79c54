//! The RSSM's settings, with DreamerV1's values as defaults.

use divergence::{DivergenceConfig, DivergenceKind};
use ls3c::{CellKind, Ls3cBias, Transition};
use serde::{Deserialize, Serialize};

/// The family of the stochastic latent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum LatentKind {
    /// A diagonal Gaussian of `stoch` dimensions with `std = softplus(·) + min_std` (DreamerV1).
    #[default]
    Gaussian,
    /// `stoch` categorical variables of `classes` classes each, sampled as straight-through
    /// one-hot vectors, optionally mixed with `unimix` of the uniform distribution
    /// (DreamerV2: 32 × 32; DreamerV3 adds unimix 0.01).
    Categorical,
}

/// The activation of the RSSM's hidden layers (`img1`, `img2`, `obs1`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HiddenAct {
    /// ELU (DreamerV1, V2).
    #[default]
    Elu,
    /// SiLU `x·σ(x)` (DreamerV3).
    Silu,
}

impl HiddenAct {
    /// The `nn` activation it names.
    pub fn activation(self) -> nn::layers::Activation {
        match self {
            HiddenAct::Elu => nn::layers::Activation::Elu,
            HiddenAct::Silu => nn::layers::Activation::Silu,
        }
    }
}

/// A combination of settings that no RSSM has.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid rssm config: {0}")]
pub struct InvalidRssmConfig(pub String);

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
    /// Free nats on the batch-and-time mean (`true`, DreamerV1/V2) or on every step before the
    /// mean (`false`, DreamerV3's free bits). Default true.
    pub free_avg: bool,
    /// The latent family, `"gaussian"` or `"categorical"`. Default `"gaussian"`.
    pub latent: LatentKind,
    /// Categorical only: classes per variable `K`. Default 32.
    pub classes: usize,
    /// Categorical only: the uniform mixture `u` in `p = (1 − u)·softmax(ℓ) + u/K`, applied to
    /// prior and posterior before sampling and the divergence (DreamerV3: 0.01). Default 0.
    pub unimix: f32,
    /// Gaussian only: added to the softplus of the std head. Default 0.1.
    pub min_std: f32,
    /// The hidden layers' activation. Default `elu`; DreamerV3 `silu`.
    pub act: HiddenAct,
    /// Whether a layer norm (ε = 1e-3, learnt scale and shift) sits between each hidden layer
    /// and its activation, those layers then without bias (DreamerV3). Default false.
    pub layer_norm: bool,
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
            free_avg: true,
            latent: LatentKind::Gaussian,
            classes: 32,
            unimix: 0.0,
            min_std: 0.1,
            act: HiddenAct::Elu,
            layer_norm: false,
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
            free_avg: self.free_avg,
        }
    }

    /// Length of a latent sample: `stoch` (Gaussian) or `stoch · classes` (categorical, the
    /// flattened one-hot vectors).
    pub fn stoch_dim(&self) -> usize {
        match self.latent {
            LatentKind::Gaussian => self.stoch,
            LatentKind::Categorical => self.stoch * self.classes,
        }
    }

    /// Length of the model feature `[stoch sample, deter]`.
    pub fn feature_dim(&self) -> usize {
        self.stoch_dim() + self.deter
    }

    /// Checks the combination of settings.
    ///
    /// # Errors
    /// Zero sizes, a categorical latent with fewer than 2 classes, `unimix` outside `[0, 1)` or
    /// on a Gaussian latent, or a divergence the latent does not support (DCD and W₂ between
    /// categoricals).
    pub fn validate(&self) -> Result<(), InvalidRssmConfig> {
        let bad = |m: String| Err(InvalidRssmConfig(m));
        for (key, v) in [
            ("stoch", self.stoch),
            ("deter", self.deter),
            ("hidden", self.hidden),
            ("action", self.action),
            ("embed", self.embed),
        ] {
            if v == 0 {
                return bad(format!("`{key}` must be positive"));
            }
        }
        match self.latent {
            LatentKind::Gaussian if self.unimix != 0.0 => {
                bad("`unimix` applies to categorical latents only".into())
            }
            LatentKind::Categorical if self.classes < 2 => {
                bad(format!("`classes` = {} (needs at least 2)", self.classes))
            }
            LatentKind::Categorical if !(0.0..1.0).contains(&self.unimix) => bad(format!(
                "`unimix` = {} (needs 0 <= unimix < 1)",
                self.unimix
            )),
            LatentKind::Categorical if !self.divergence.supports_categorical() => bad(format!(
                "divergence `{}` is defined for gaussian latents only (categorical: kl, hellinger)",
                self.divergence
            )),
            _ => Ok(()),
        }
    }
}
