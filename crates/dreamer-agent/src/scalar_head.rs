//! A head that predicts one scalar per feature row (reward, value): a unit-variance Normal's
//! mean (DreamerV1, V2) or DreamerV3's two-hot categorical over bins in symlog space.
//!
//! Two-hot (DreamerV3 eq. for the reward and critic): for a target `y`, the bins `bₖ ≤ symlog y
//! < bₖ₊₁` share the weight by distance, the loss is `−Σᵢ twohot(symlog y)ᵢ·log_softmax(ℓ)ᵢ` and
//! the prediction is `symexp(Σᵢ softmax(ℓ)ᵢ·bᵢ)`, differentiable in the logits (the actor's
//! gradient flows through the reward and value predictions). With `heads.two_hot_space =
//! "symexp"` the bins are `symexp(bₖ)`, the target `y` itself and the prediction `Σᵢ pᵢ·symexp(bᵢ)`
//! ([`TwoHotSpace`]).

use nn::dist::{symexp_bins, uniform_bins, TwoHot};
use nn::layers::Mlp;
use nn::ops::symlog::symlog;
use nn::{ParamStore, Tensor, Var};
use rand::Rng;

use crate::config::TwoHotSpace;
use crate::networks::{dense_head, unit_normal_log_prob};
use crate::{HeadsConfig, ScalarDist};

/// A scalar head: its network and how its output reads.
#[derive(Clone, Debug)]
pub struct ScalarHead {
    /// Feature → one mean (Normal) or one logit per bin (two-hot).
    pub net: Mlp,
    /// The bins (two-hot), in the space of [`ScalarHead::space`], or none (Normal).
    pub bins: Option<Vec<f32>>,
    /// Where the bins lie and the prediction is averaged.
    pub space: TwoHotSpace,
}

impl ScalarHead {
    /// `feature → layers × units → 1` (or `→ bins`), registered under `name/`. A two-hot head's
    /// output layer starts at zero (DreamerV3), so it first predicts exactly 0.
    pub fn new(
        name: &str,
        (feature, units, layers): (usize, usize, usize),
        dist: ScalarDist,
        style: &HeadsConfig,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let bins = match dist {
            ScalarDist::Normal => None,
            ScalarDist::TwoHot => Some(match style.two_hot_space {
                TwoHotSpace::Symlog => uniform_bins(style.bins, -style.bin_range, style.bin_range),
                TwoHotSpace::Symexp => symexp_bins(style.bins, style.bin_range),
            }),
        };
        let out = bins.as_ref().map_or(1, Vec::len);
        let zero = bins.is_some();
        let net = dense_head(
            name,
            (feature, units, layers, out),
            (style, zero),
            store,
            rng,
        );
        ScalarHead {
            net,
            bins,
            space: style.two_hot_space,
        }
    }

    /// The raw output: means `[N, 1]` or logits `[N, bins]`.
    pub fn forward<'t>(&self, feature: Var<'t>) -> Var<'t> {
        self.net.forward(feature)
    }

    /// The predicted value of each row `[N, 1]` from [`ScalarHead::forward`]'s output.
    pub fn mean<'t>(&self, out: Var<'t>) -> Var<'t> {
        match &self.bins {
            None => out,
            Some(bins) => match self.space {
                TwoHotSpace::Symlog => TwoHot::new(out, bins).mean().symexp(),
                // Bins from −4.9e8 to 4.9e8: summed in mirrored pairs (HEAD sums from both ends).
                TwoHotSpace::Symexp => TwoHot::new(out, bins).mean_symmetric(),
            },
        }
    }

    /// The predicted value of each row `[N, 1]` at `feature`: [`ScalarHead::mean`] of
    /// [`ScalarHead::forward`].
    pub fn predict<'t>(&self, feature: Var<'t>) -> Var<'t> {
        self.mean(self.forward(feature))
    }

    /// `ln p(target)` of each row `[N]` under the output; `targets` has one value per row.
    pub fn log_prob<'t>(&self, out: Var<'t>, targets: &[f32]) -> Var<'t> {
        match &self.bins {
            None => {
                let n = targets.len();
                let x = out.tape().constant(Tensor::from_slice(targets, [n, 1]));
                unit_normal_log_prob(out, x)
            }
            Some(bins) => {
                let y: Vec<f32> = match self.space {
                    TwoHotSpace::Symlog => targets.iter().map(|&v| symlog(v)).collect(),
                    TwoHotSpace::Symexp => targets.to_vec(),
                };
                TwoHot::new(out, bins).log_prob(&y)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn head(dist: ScalarDist) -> (ParamStore, ScalarHead) {
        head_in(dist, TwoHotSpace::Symlog)
    }

    fn head_in(dist: ScalarDist, space: TwoHotSpace) -> (ParamStore, ScalarHead) {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let style = HeadsConfig {
            two_hot_space: space,
            ..HeadsConfig::default()
        };
        let h = ScalarHead::new("reward", (3, 8, 1), dist, &style, &mut store, &mut rng);
        (store, h)
    }

    #[test]
    fn two_hot_head_starts_at_zero_and_its_target_round_trips() {
        let (store, h) = head(ScalarDist::TwoHot);
        let tape = nn::Tape::new(&store);
        let x = tape.constant(Tensor::from_vec(
            vec![0.3, -1.0, 2.0, 5.0, 0.0, 1.0],
            [2, 3],
        ));
        let out = h.forward(x);
        assert_eq!(out.dims(), vec![2, 255]);
        let mean = h.mean(out).value();
        assert!(mean.data().iter().all(|v| v.abs() < 1e-4), "{mean:?}");
        // Logits equal to the log of a target's two-hot encoding predict that target back.
        for target in [0.0f32, 0.37, -4.2, 150.0] {
            let bins = h.bins.as_ref().unwrap();
            let enc = nn::dist::two_hot(&[symlog(target)], bins);
            let logits = tape.constant(enc.map(|w| w.max(1e-30).ln()));
            let back = h.mean(logits).item();
            assert!(
                (back - target).abs() < 1e-3 * target.abs().max(1.0),
                "{target} came back as {back}"
            );
            // ... and its loss is lowest under those logits, not under a neighbour's.
            let other = nn::dist::two_hot(&[symlog(target + 1.0)], bins);
            let other = tape.constant(other.map(|w| w.max(1e-30).ln()));
            let at = h.log_prob(logits, &[target]).item();
            let off = h.log_prob(other, &[target]).item();
            assert!(
                at > off,
                "{target}: ln p {at} vs {off} under a neighbour's logits"
            );
        }
    }

    /// The logits of an even mixture of the two-hot encodings of `targets`, as a head whose
    /// training targets spread that way learns them.
    fn mixture_logits(h: &ScalarHead, targets: &[f32]) -> Tensor {
        let bins = h.bins.as_ref().unwrap();
        let encode = |y: f32| match h.space {
            TwoHotSpace::Symlog => symlog(y),
            TwoHotSpace::Symexp => y,
        };
        let mut mix = vec![0.0f32; bins.len()];
        for &t in targets {
            let enc = nn::dist::two_hot(&[encode(t)], bins);
            for (m, w) in mix.iter_mut().zip(enc.data()) {
                *m += w / targets.len() as f32;
            }
        }
        Tensor::from_vec(
            mix.iter().map(|w| w.max(1e-30).ln()).collect(),
            [1, bins.len()],
        )
    }

    #[test]
    fn symexp_space_predicts_the_mean_of_spread_targets_and_symlog_space_underestimates_it() {
        let spread = [1.0f32, 100.0];
        let mean_of = |space| {
            let (store, h) = head_in(ScalarDist::TwoHot, space);
            let tape = nn::Tape::new(&store);
            let logits = tape.constant(mixture_logits(&h, &spread));
            h.mean(logits).item()
        };
        let linear = mean_of(TwoHotSpace::Symexp);
        assert!((linear - 50.5).abs() < 0.05, "symexp space: {linear}");
        // symexp((symlog 1 + symlog 100) / 2) = symexp((0.693 + 4.615) / 2) ≈ 13.2.
        let logspace = mean_of(TwoHotSpace::Symlog);
        assert!(
            logspace < 15.0 && logspace > 12.0,
            "symlog space: {logspace}"
        );
        // One target alone comes back in either space.
        for space in [TwoHotSpace::Symlog, TwoHotSpace::Symexp] {
            let (store, h) = head_in(ScalarDist::TwoHot, space);
            let tape = nn::Tape::new(&store);
            for target in [0.0f32, 0.37, -4.2, 150.0] {
                let back = h.mean(tape.constant(mixture_logits(&h, &[target]))).item();
                assert!(
                    (back - target).abs() < 1e-3 * target.abs().max(1.0),
                    "{space:?}: {target} came back as {back}"
                );
            }
            // And a zero output layer predicts 0 (the bins are symmetric about it).
            let x = tape.constant(Tensor::from_vec(vec![0.3, -1.0, 2.0], [1, 3]));
            assert!(h.predict(x).item().abs() < 1e-3, "{space:?}");
        }
    }

    #[test]
    fn normal_head_is_the_unit_normal_on_its_mean() {
        let (store, h) = head(ScalarDist::Normal);
        let tape = nn::Tape::new(&store);
        let out = tape.constant(Tensor::from_vec(vec![0.5, -1.0], [2, 1]));
        assert_eq!(h.mean(out).value().data(), &[0.5, -1.0]);
        let lp = h.log_prob(out, &[0.5, 1.0]).value();
        let c = -0.918_938_5;
        assert!((lp.data()[0] - c).abs() < 1e-6);
        assert!((lp.data()[1] - (c - 2.0)).abs() < 1e-6);
    }
}
