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

/// Where a two-hot head's bins are spaced and its prediction averaged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TwoHotSpace {
    /// Bins evenly spaced in symlog space, the target encoded as `symlog y`, the prediction
    /// `symexp(Σ pᵢ bᵢ)` (the 2023 release). Averaging in symlog space underestimates a spread
    /// of targets: for 1 and 100 at even odds it predicts about 10, not 50.5.
    #[default]
    Symlog,
    /// Bins at `symexp` of those points, the target encoded as `y`, the prediction `Σ pᵢ bᵢ`
    /// (danijar/dreamerv3's later releases): the mean of the predicted distribution itself.
    Symexp,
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
    /// Where the two-hot bins are spaced and averaged ([`TwoHotSpace`]). Default `symlog`.
    pub two_hot_space: TwoHotSpace,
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
            two_hot_space: TwoHotSpace::Symlog,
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

/// What the actor's mean penalty `c·mean(μ²)` (`train.actor_mean_reg`) is measured against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanRegScale {
    /// The penalty is added as it is (DreamerV1, V2: their objective is the λ-return itself).
    #[default]
    Fixed,
    /// Divided by the return scale `S` of `train.return_norm = "percentile"`, as the
    /// objective is: the penalty keeps the weight against the returns it has without
    /// normalisation, however far `S` grows (without it, the penalty's share of the actor's
    /// gradient grows with `S`). The same as `fixed` without return normalisation.
    ReturnScale,
}

impl MeanRegScale {
    /// The factor on `c·mean(μ²)` in the actor's loss, given the step's return scale `S`
    /// (`None` without return normalisation, or before it has a scale).
    pub fn factor(self, return_scale: Option<f32>) -> f32 {
        match (self, return_scale) {
            (MeanRegScale::ReturnScale, Some(s)) => 1.0 / s,
            _ => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under percentile normalisation the objective's gradient is `∝ 1/S`; the penalty's is
    /// `∝ factor`. Their ratio `factor·S` must not depend on `S` when the penalty is scaled,
    /// and does when it is fixed (the unscaled penalty DreamerV3 runs suffered from).
    #[test]
    fn a_scaled_penalty_keeps_its_weight_against_the_objective() {
        let ratio = |mode: MeanRegScale, s: f32| mode.factor(Some(s)) * s;
        for s in [1.0, 4.0, 59.0, 1000.0] {
            assert!(
                (ratio(MeanRegScale::ReturnScale, s) - 1.0).abs() < 1e-6,
                "S = {s}"
            );
        }
        assert_eq!(
            ratio(MeanRegScale::Fixed, 59.0),
            59.0 * ratio(MeanRegScale::Fixed, 1.0)
        );
        // Without normalisation there is no scale to follow.
        assert_eq!(MeanRegScale::ReturnScale.factor(None), 1.0);
        assert_eq!(MeanRegScale::Fixed.factor(Some(59.0)), 1.0);
    }
}
