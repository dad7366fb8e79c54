//! `[heads]`: how the world model's heads and the critic read features and predict (DreamerV1's
//! choices by default; DreamerV3 changes every one), and the return normalisation of `[train]`.

use rssm::HiddenAct;
use serde::{Deserialize, Serialize};

/// The distribution a scalar head (reward, value) predicts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalarDist {
    /// The mean of a unit-variance Normal (DreamerV1, V2).
    #[default]
    Normal,
    /// DreamerV3's two-hot categorical over `heads.bins` bins evenly spaced in symlog space over
    /// `[−heads.bin_range, heads.bin_range]`; its value is `symexp(Σ pᵢ bᵢ)`, its output layer
    /// starts at zero (so every head starts out predicting 0).
    TwoHot,
}

/// `[heads]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadsConfig {
    /// Hidden activation of the reward, discount, value and actor heads. Default `elu`;
    /// DreamerV3 `silu`.
    pub act: HiddenAct,
    /// Whether those heads put a layer norm (ε = 1e-3) before each hidden activation, the
    /// layers then without bias. Default false; DreamerV3 true.
    pub layer_norm: bool,
    /// The reward head's distribution. Default `normal`; DreamerV3 `two_hot`.
    pub reward: ScalarDist,
    /// The value head's distribution. Default `normal`; DreamerV3 `two_hot`.
    pub value: ScalarDist,
    /// Bins of a two-hot head. Default 255 (DreamerV3).
    pub bins: usize,
    /// The two-hot bins span `[−bin_range, bin_range]` in symlog space. Default 20 (DreamerV3).
    pub bin_range: f32,
    /// Whether vector observations pass through `symlog` before the encoder and the vector
    /// decoder regresses `symlog(x)` by squared error instead of a unit Normal on `x`
    /// (DreamerV3's `symlog_mse`). Default false.
    pub symlog_vectors: bool,
}

impl Default for HeadsConfig {
    fn default() -> Self {
        HeadsConfig {
            act: HiddenAct::Elu,
            layer_norm: false,
            reward: ScalarDist::Normal,
            value: ScalarDist::Normal,
            bins: 255,
            bin_range: 20.0,
            symlog_vectors: false,
        }
    }
}

/// How the λ-returns are scaled before they drive the actor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReturnNorm {
    /// Unscaled (DreamerV1, V2).
    #[default]
    None,
    /// DreamerV3: divided by `max(limit, hi − lo)`, where `lo` and `hi` are EMAs (decay
    /// `train.return_norm_decay`) of each batch's 5th and 95th percentile of the λ-returns;
    /// returns whose spread is below `train.return_norm_limit` are never scaled up.
    Percentile,
}
