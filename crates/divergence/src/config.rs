//! The prior/posterior loss term, chosen by name: `"kl"`, `"hellinger"`, `"dcd"` or
//! `"w2_squared"`, with DreamerV1's free nats and DreamerV2's balancing as options.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use nn::dist::Normal;
use nn::Var;
use serde::{Deserialize, Serialize};

use crate::ops::safe_sqrt;
use crate::{categorical, gaussian};

/// Which divergence measures the prior against the posterior.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceKind {
    /// `KL(q ‖ p)`, DreamerV1.
    #[default]
    Kl,
    /// The Hellinger distance `H(p, q)`.
    Hellinger,
    /// The Displacement-Covariance Distance (paper eq. 4).
    Dcd,
    /// The squared 2-Wasserstein distance, the smooth variant of DCD.
    W2Squared,
}

/// A divergence name that is not one of [`DivergenceKind`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown divergence `{0}` (known: kl, hellinger, dcd, w2_squared)")]
pub struct UnknownDivergence(pub String);

impl FromStr for DivergenceKind {
    type Err = UnknownDivergence;
    fn from_str(s: &str) -> Result<Self, UnknownDivergence> {
        match s {
            "kl" => Ok(Self::Kl),
            "hellinger" => Ok(Self::Hellinger),
            "dcd" => Ok(Self::Dcd),
            "w2_squared" => Ok(Self::W2Squared),
            other => Err(UnknownDivergence(other.to_string())),
        }
    }
}

impl fmt::Display for DivergenceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Kl => "kl",
            Self::Hellinger => "hellinger",
            Self::Dcd => "dcd",
            Self::W2Squared => "w2_squared",
        })
    }
}

impl DivergenceKind {
    /// Per-row divergence between posterior `q` and prior `p` (`KL(q ‖ p)` for [`Self::Kl`]; the
    /// others are symmetric).
    pub fn between<'t>(self, q: &Normal<'t>, p: &Normal<'t>) -> Var<'t> {
        match self {
            Self::Kl => gaussian::kl(q, p),
            Self::Hellinger => gaussian::hellinger(p, q),
            Self::Dcd => gaussian::dcd(p, q),
            Self::W2Squared => gaussian::w2_sq(p, q),
        }
    }

    /// Whether it is defined between categorical latents (KL and Hellinger; DCD and W₂ need a
    /// ground metric between classes, which categories do not have).
    pub fn supports_categorical(self) -> bool {
        matches!(self, Self::Kl | Self::Hellinger)
    }

    /// The free-bits threshold used when the config gives none: DreamerV1's 3 nats for KL, 0 for
    /// the others (their values live on other scales: Hellinger is at most 1).
    pub fn default_free(self) -> f32 {
        match self {
            Self::Kl => 3.0,
            _ => 0.0,
        }
    }
}

/// How the divergence enters the world-model loss.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DivergenceConfig {
    /// The divergence. Default `"kl"`.
    pub kind: DivergenceKind,
    /// Free nats `F`: the loss is `max(F, mean divergence)`, the maximum taken after averaging
    /// over batch and time as DreamerV1 does. Default `None`: [`DivergenceKind::default_free`].
    pub free: Option<f32>,
    /// Balancing weight `α` (DreamerV2, 0.8 there): `α·max(F, D(sg q, p)) + (1−α)·max(F, D(q, sg p))`.
    /// Default `None`: one term with gradients into both (DreamerV1).
    pub balance: Option<f32>,
    /// Loss scale `β`. Default 1 (DreamerV1's `kl_scale`).
    pub scale: f32,
    /// Where the free nats apply: `true` to the mean over batch and time (DreamerV1, DreamerV2's
    /// `free_avg`), `false` to each row before the mean (DreamerV3's per-step free bits).
    /// Default true.
    pub free_avg: bool,
}

impl Default for DivergenceConfig {
    /// DreamerV1: KL, 3 free nats, no balancing, scale 1.
    fn default() -> Self {
        Self::new(DivergenceKind::Kl)
    }
}

/// The divergence's named terms, their weights and sum, and the raw (mean, unclamped) divergence
/// for logging.
#[derive(Clone)]
pub struct DivLoss<'t> {
    /// `β · unscaled`: add it to the world-model loss.
    pub loss: Var<'t>,
    /// `Σ_k weights_k · terms_k`, before the scale `β` (a world model that weighs its terms
    /// itself multiplies this by `β`, which gives `loss` bit for bit).
    pub unscaled: Var<'t>,
    /// The terms after free nats, before weighting. Balanced (DreamerV2/V3): `dyn`, the
    /// divergence with the posterior's gradient stopped (trains the prior), and `rep`, with the
    /// prior's stopped (trains the representation). Not balanced (DreamerV1): one term `div`
    /// with gradients into both, as that loss has no dyn/rep split.
    pub terms: BTreeMap<&'static str, Var<'t>>,
    /// Each term's weight: `α` for `dyn`, `1 − α` for `rep`, 1 for `div`. The same keys as
    /// `terms`.
    pub weights: BTreeMap<&'static str, f32>,
    /// `mean D(q, p)` over all rows, before free nats and scaling.
    pub value: Var<'t>,
}

impl DivergenceConfig {
    /// `kind` with DreamerV1's settings: default free nats, no balancing, scale 1.
    pub fn new(kind: DivergenceKind) -> Self {
        DivergenceConfig {
            kind,
            free: None,
            balance: None,
            scale: 1.0,
            free_avg: true,
        }
    }

    /// The free-nats threshold in effect.
    pub fn free_nats(&self) -> f32 {
        self.free.unwrap_or_else(|| self.kind.default_free())
    }

    /// The loss between Gaussian posterior `q` and prior `p`, each `[.., S]`.
    ///
    /// Derivative: that of the divergence where `mean D > F`, zero where the free nats clamp it
    /// (`max(F, x)` is `clamp(x, F, ∞)`).
    pub fn loss<'t>(&self, q: &Normal<'t>, p: &Normal<'t>) -> DivLoss<'t> {
        let sg = |n: &Normal<'t>| Normal::new(n.mean.detach(), n.std.detach());
        self.loss_by(|stop_q, stop_p| {
            let q = if stop_q { sg(q) } else { *q };
            let p = if stop_p { sg(p) } else { *p };
            self.kind.between(&q, &p)
        })
    }

    /// The loss between products of categoricals given by their logits `[N, S, K]` (posterior
    /// `q`, prior `p`; DreamerV2/V3's latents). KL and Hellinger only: the others need a ground
    /// metric between classes ([`DivergenceKind::supports_categorical`]).
    ///
    /// # Panics
    /// For a divergence that does not support categorical latents (configs are checked first).
    pub fn loss_categorical<'t>(&self, q_logits: Var<'t>, p_logits: Var<'t>) -> DivLoss<'t> {
        assert!(
            self.kind.supports_categorical(),
            "divergence `{}` is defined for Gaussian latents only",
            self.kind
        );
        self.loss_by(|stop_q, stop_p| {
            let q = if stop_q { q_logits.detach() } else { q_logits };
            let p = if stop_p { p_logits.detach() } else { p_logits };
            match self.kind {
                DivergenceKind::Kl => categorical::kl(q, p),
                _ => safe_sqrt(categorical::hellinger_sq(p, q)),
            }
        })
    }

    /// The loss from `between(stop_q, stop_p)`, the per-row divergence with the gradient into the
    /// posterior (`stop_q`) or the prior (`stop_p`) stopped, with free nats, balancing and scale.
    fn loss_by<'t>(&self, between: impl Fn(bool, bool) -> Var<'t>) -> DivLoss<'t> {
        let free = self.free_nats();
        let free_bits = |rows: Var<'t>| {
            if self.free_avg {
                rows.mean().clamp(free, f32::INFINITY)
            } else {
                rows.clamp(free, f32::INFINITY).mean()
            }
        };
        let rows = between(false, false);
        let (terms, weights) = match self.balance {
            None => (
                BTreeMap::from([("div", free_bits(rows))]),
                BTreeMap::from([("div", 1.0)]),
            ),
            Some(alpha) => {
                let prior_term = free_bits(between(true, false));
                let post_term = free_bits(between(false, true));
                (
                    BTreeMap::from([("dyn", prior_term), ("rep", post_term)]),
                    BTreeMap::from([("dyn", alpha), ("rep", 1.0 - alpha)]),
                )
            }
        };
        // Summed in key order, `dyn` before `rep`: the order this sum was always computed in.
        let unscaled = terms
            .iter()
            .map(|(k, t)| *t * weights[k])
            .reduce(|a, b| a + b)
            .expect("a divergence has at least one term");
        DivLoss {
            loss: unscaled * self.scale,
            unscaled,
            terms,
            weights,
            value: rows.mean(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::{tape, Tensor};

    #[test]
    fn names_round_trip() {
        for k in [
            DivergenceKind::Kl,
            DivergenceKind::Hellinger,
            DivergenceKind::Dcd,
            DivergenceKind::W2Squared,
        ] {
            assert_eq!(k.to_string().parse::<DivergenceKind>(), Ok(k));
        }
        assert!("js".parse::<DivergenceKind>().is_err());
    }

    fn grads(cfg: DivergenceConfig, shift: f32) -> (f32, Vec<f32>, Vec<f32>) {
        let t = tape();
        let qm = t.leaf(Tensor::full([4, 3], shift));
        let pm = t.leaf(Tensor::zeros([4, 3]));
        let sd = t.constant(Tensor::ones([4, 3]));
        let l = cfg.loss(&Normal::new(qm, sd), &Normal::new(pm, sd));
        let lv = l.loss.item();
        let g = t.backward(l.loss).unwrap();
        (
            lv,
            g.wrt(qm).unwrap().data().to_vec(),
            g.wrt(pm).unwrap().data().to_vec(),
        )
    }

    #[test]
    fn free_nats_clamp_the_batch_mean() {
        // KL per row = 3·0.5·shift² = 1.5 for shift 1: below 3 nats, so clamped, no gradient.
        let (lv, gq, gp) = grads(DivergenceConfig::new(DivergenceKind::Kl), 1.0);
        assert_eq!(lv, 3.0);
        assert!(gq.iter().chain(&gp).all(|g| *g == 0.0));
        // shift 2: KL = 6 > 3, gradient (μ_q − μ_p)/σ²/rows = 2/4.
        let (lv, gq, _) = grads(DivergenceConfig::new(DivergenceKind::Kl), 2.0);
        assert!((lv - 6.0).abs() < 1e-5);
        assert!(gq.iter().all(|g| (g - 0.5).abs() < 1e-6));
    }

    #[test]
    fn terms_are_dyn_and_rep_when_balanced_and_one_div_otherwise() {
        let t = tape();
        let q = Normal::new(
            t.constant(Tensor::full([4, 3], 2.0)),
            t.constant(Tensor::ones([4, 3])),
        );
        let p = Normal::new(
            t.constant(Tensor::zeros([4, 3])),
            t.constant(Tensor::full([4, 3], 1.5)),
        );
        let v1 = DivergenceConfig {
            scale: 0.6,
            ..DivergenceConfig::new(DivergenceKind::Kl)
        };
        let l = v1.loss(&q, &p);
        assert_eq!(l.terms.keys().copied().collect::<Vec<_>>(), ["div"]);
        assert_eq!(
            l.weights.keys().collect::<Vec<_>>(),
            l.terms.keys().collect::<Vec<_>>()
        );
        assert_eq!(l.terms["div"].item(), l.value.item().max(3.0));
        assert_eq!(l.loss.item(), (l.terms["div"] * 1.0 * 0.6).item());
        let v3 = DivergenceConfig {
            balance: Some(0.8333333),
            free: Some(1.0),
            free_avg: false,
            ..v1
        };
        let l = v3.loss(&q, &p);
        assert_eq!(l.terms.keys().copied().collect::<Vec<_>>(), ["dyn", "rep"]);
        assert_eq!(l.weights["rep"], 1.0 - 0.8333333);
        // The two terms differ only in where the gradient stops: the same value.
        assert_eq!(l.terms["dyn"].item(), l.terms["rep"].item());
        let want = (l.terms["dyn"] * 0.8333333 + l.terms["rep"] * (1.0 - 0.8333333)) * 0.6;
        assert_eq!(l.loss.item().to_bits(), want.item().to_bits());
        assert_eq!(l.loss.item().to_bits(), (l.unscaled * 0.6).item().to_bits());
    }

    #[test]
    fn balancing_splits_the_gradient() {
        let plain = DivergenceConfig {
            free: Some(0.0),
            ..DivergenceConfig::new(DivergenceKind::Kl)
        };
        let bal = DivergenceConfig {
            balance: Some(0.8),
            ..plain
        };
        let (l0, gq0, gp0) = grads(plain, 2.0);
        let (l1, gq1, gp1) = grads(bal, 2.0);
        assert!((l0 - l1).abs() < 1e-5);
        for (a, b) in gq0.iter().zip(&gq1) {
            assert!((0.2 * a - b).abs() < 1e-6, "posterior gets (1 − α)");
        }
        for (a, b) in gp0.iter().zip(&gp1) {
            assert!((0.8 * a - b).abs() < 1e-6, "prior gets α");
        }
    }
}
