//! The actor's action distribution, chosen by `model.actor_dist`.
//!
//! - `tanh_normal` (DreamerV1, V2): `a = tanh(u)`, `u ~ N(s·tanh(μ/s), σ)` with
//!   `σ = softplus(x + softplus⁻¹(init)) + min`; its entropy is the one-sample estimate
//!   `−ln π(a)`, the tanh's change of variables included.
//! - `bounded_normal` (DreamerV3's continuous actor, the 2023 release's `nets.py`):
//!   `a ~ N(tanh(μ), σ)` with `σ = (max − min)·sigmoid(x + 2) + min`, so the std cannot collapse
//!   below `min` nor grow past `max`; its entropy is the Normal's own, `Σ_d (½ + ln √(2π) + ln σ)`.
//!   A sample can leave `[-1, 1]`: what the world model and the simulator receive is
//!   `a·sg(1/max(1, |a|))` per component (the release's `action_clip`), equal to the clamp in
//!   value while the gradient still flows into `a`.

use nn::dist::{Normal, TanhNormal};
use nn::layers::Mlp;
use nn::{Tensor, Var};
use serde::{Deserialize, Serialize};

/// `model.actor_dist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorDist {
    /// `tanh(u)`, `u ~ N(s·tanh(μ/s), softplus(x + softplus⁻¹(init)) + min)` (DreamerV1).
    #[default]
    TanhNormal,
    /// `N(tanh(μ), (max − min)·sigmoid(x + 2) + min)`, actions clipped to `[-1, 1]` (DreamerV3).
    BoundedNormal,
}

/// The actor: features → an action distribution over `[motor, steering]`.
#[derive(Clone, Debug)]
pub struct Actor {
    /// Feature → `[μ, x]` (`2·2`).
    pub net: Mlp,
    /// Which distribution the outputs parameterise.
    pub kind: ActorDist,
    /// `s` of the tanh-Normal's `s·tanh(μ/s)`.
    pub mean_scale: f32,
    /// `softplus⁻¹(init_std)` (tanh-Normal).
    pub raw_init_std: f32,
    /// Floor of the std.
    pub min_std: f32,
    /// Ceiling of the std (bounded Normal).
    pub max_std: f32,
}

impl Actor {
    /// The action distribution at `feature`.
    ///
    /// # Shapes
    /// `feature: [N, F]` → a distribution over `[N, 2]`.
    pub fn dist<'t>(&self, feature: Var<'t>) -> ActionDist<'t> {
        let out = self.net.forward(feature);
        let (mu, x) = (out.slice_last(0, 2), out.slice_last(2, 2));
        match self.kind {
            ActorDist::TanhNormal => {
                let s = self.mean_scale;
                let mean = (mu * (1.0 / s)).tanh() * s;
                let std = (x + self.raw_init_std).softplus() + self.min_std;
                ActionDist::Tanh(TanhNormal::new(mean, std))
            }
            ActorDist::BoundedNormal => {
                let std = (x + 2.0).sigmoid() * (self.max_std - self.min_std) + self.min_std;
                ActionDist::Bounded {
                    normal: Normal::new(mu.tanh(), std),
                    pre_tanh_mean: mu,
                }
            }
        }
    }
}

/// One of [`ActorDist`]'s distributions at a batch of features.
#[derive(Clone, Copy)]
pub enum ActionDist<'t> {
    /// `tanh(u)`, `u ~` the base Normal.
    Tanh(TanhNormal<'t>),
    /// `N(tanh(μ), σ)`, clipped on use.
    Bounded {
        /// `N(tanh(μ), σ)`.
        normal: Normal<'t>,
        /// `μ`.
        pre_tanh_mean: Var<'t>,
    },
}

/// A reparameterised sample: the action the world model receives and the raw draw whose
/// density the entropy term reads.
pub struct ActionSample<'t> {
    /// In `[-1, 1]²`, differentiable in the distribution's parameters.
    pub action: Var<'t>,
    /// `u` (tanh-Normal, before the squashing) or `a` before the clip (bounded Normal).
    pub raw: Var<'t>,
}

impl<'t> ActionDist<'t> {
    /// The mean before the squashing: what `train.actor_mean_reg` penalises and the diagnostics
    /// log (the tanh-Normal's `s·tanh(μ/s)`, the bounded Normal's `μ`).
    pub fn pre_tanh_mean(&self) -> Var<'t> {
        match self {
            ActionDist::Tanh(d) => d.base.mean,
            ActionDist::Bounded { pre_tanh_mean, .. } => *pre_tanh_mean,
        }
    }

    /// The std of the Normal underneath.
    pub fn std(&self) -> Var<'t> {
        match self {
            ActionDist::Tanh(d) => d.base.std,
            ActionDist::Bounded { normal, .. } => normal.std,
        }
    }

    /// A reparameterised sample from standard normal `noise` (`[N, 2]`).
    pub fn rsample(&self, noise: &Tensor) -> ActionSample<'t> {
        match self {
            ActionDist::Tanh(d) => {
                let (action, raw) = d.rsample(noise);
                ActionSample { action, raw }
            }
            ActionDist::Bounded { normal, .. } => {
                let raw = normal.rsample(noise);
                ActionSample {
                    action: clip_keep_gradient(raw),
                    raw,
                }
            }
        }
    }

    /// The per-row `−H` of the actor's entropy bonus for a sample drawn by
    /// [`ActionDist::rsample`]: the one-sample estimate `ln π(a)` (tanh-Normal, the tanh's
    /// change of variables included, so the bonus also pushes back against saturated actions),
    /// or minus the Normal's exact entropy (bounded Normal). `[N]`.
    pub fn neg_entropy(&self, sample: &ActionSample<'t>) -> Var<'t> {
        match self {
            ActionDist::Tanh(d) => d.log_prob_pre_tanh(sample.raw),
            ActionDist::Bounded { normal, .. } => -normal.entropy(),
        }
    }

    /// The deterministic action in `[-1, 1]²`: `tanh` of the tanh-Normal's base mean, or the
    /// bounded Normal's mean `tanh(μ)`.
    pub fn mode(&self) -> Var<'t> {
        match self {
            ActionDist::Tanh(d) => d.mode(),
            ActionDist::Bounded { normal, .. } => normal.mean,
        }
    }

    /// Of the samples `noise` (`[K, 2]` standard normal draws for a one-row distribution), the
    /// action of highest density (DreamerV1's evaluation action), as `[1, 2]`.
    pub fn best_of(&self, noise: &Tensor) -> Tensor {
        let (mean, std) = (self.dist_mean().value(), self.std().value());
        match self {
            ActionDist::Tanh(_) => {
                crate::agent::best_of_samples(mean.data(), std.data(), noise.data())
            }
            ActionDist::Bounded { .. } => {
                best_of_normal_samples(mean.data(), std.data(), noise.data())
            }
        }
    }

    /// The mean of the Normal underneath.
    fn dist_mean(&self) -> Var<'t> {
        match self {
            ActionDist::Tanh(d) => d.base.mean,
            ActionDist::Bounded { normal, .. } => normal.mean,
        }
    }
}

/// `a·sg(1/max(1, |a|))` per component: the clamp to `[-1, 1]` in value, with the gradient of
/// `a` scaled by the same constant (so a sample past the bound still tells the actor which way).
pub fn clip_keep_gradient(a: Var<'_>) -> Var<'_> {
    let value = a.value();
    let factor: Vec<f32> = value
        .data()
        .iter()
        .map(|v| 1.0 / v.abs().max(1.0))
        .collect();
    a * a.tape().constant(Tensor::from_vec(factor, value.dims()))
}

/// Of the Normal samples `μ + σ·ε_k`, the one of highest density (the one of least
/// `Σ_d ε_d²`), clamped to `[-1, 1]`, as `[1, d]`.
pub fn best_of_normal_samples(mean: &[f32], std: &[f32], noise: &[f32]) -> Tensor {
    let d = mean.len();
    let mut best = (f32::INFINITY, 0);
    for (k, eps) in noise.chunks_exact(d).enumerate() {
        let sq: f32 = eps.iter().map(|e| e * e).sum();
        if sq < best.0 {
            best = (sq, k);
        }
    }
    let eps = &noise[best.1 * d..(best.1 + 1) * d];
    let a = (0..d)
        .map(|i| (mean[i] + std[i] * eps[i]).clamp(-1.0, 1.0))
        .collect();
    Tensor::from_vec(a, [1, d])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::dense_head;
    use crate::{DreamerConfig, HeadsConfig};
    use nn::{ParamStore, Tape};
    use rand::SeedableRng;

    /// An actor whose net passes its 4 inputs through unchanged.
    fn identity_actor(store: &mut ParamStore, kind: ActorDist) -> Actor {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut net = dense_head(
            "actor",
            (4, 4, 0, 4),
            (&HeadsConfig::default(), false),
            store,
            &mut rng,
        );
        let mut eye = vec![0.0; 16];
        for i in 0..4 {
            eye[i * 5] = 1.0;
        }
        store.set(net.layers[0].weight, Tensor::from_vec(eye, [4, 4]));
        net.layers[0].bias = None;
        Actor {
            net,
            kind,
            mean_scale: 5.0,
            raw_init_std: 0.5,
            min_std: 0.1,
            max_std: 1.0,
        }
    }

    #[test]
    fn bounded_normal_is_the_release_transform() {
        let mut store = ParamStore::new();
        let actor = identity_actor(&mut store, ActorDist::BoundedNormal);
        let tape = Tape::new(&store);
        let raw = [0.7f32, -3.0, -2.0, 40.0];
        let dist = actor.dist(tape.constant(Tensor::from_vec(raw.to_vec(), [1, 4])));
        let sigmoid = |x: f32| 1.0 / (1.0 + (-x).exp());
        let mean = dist.mode().value();
        let std = dist.std().value();
        for d in 0..2 {
            assert!((mean.data()[d] - raw[d].tanh()).abs() < 1e-6);
            let want = 0.9 * sigmoid(raw[2 + d] + 2.0) + 0.1;
            assert!(
                (std.data()[d] - want).abs() < 1e-6,
                "{} vs {want}",
                std.data()[d]
            );
        }
        // At x = −2 the std sits halfway between its bounds; a huge x reaches the ceiling.
        assert!((std.data()[0] - 0.55).abs() < 1e-6);
        assert!((std.data()[1] - 1.0).abs() < 1e-6);
        // −H is minus the Normal's entropy Σ_d (½ + ln √(2π) + ln σ), whatever the sample.
        let sample = dist.rsample(&Tensor::from_vec(vec![0.3, -0.2], [1, 2]));
        let want: f32 = std
            .data()
            .iter()
            .map(|s| 0.5 + 0.5 * (2.0 * std::f32::consts::PI).ln() + s.ln())
            .sum();
        assert!((dist.neg_entropy(&sample).item() + want).abs() < 1e-5);
    }

    #[test]
    fn a_bounded_sample_is_clipped_in_value_but_keeps_its_gradient() {
        let store = ParamStore::new();
        let tape = Tape::new(&store);
        let a = tape.leaf(Tensor::from_vec(vec![2.0, -0.5, -4.0], [1, 3]));
        let clipped = clip_keep_gradient(a);
        assert_eq!(clipped.value().data(), &[1.0, -0.5, -1.0]);
        let grads = tape.backward(clipped.sum()).unwrap();
        // d(a·sg(1/max(1,|a|)))/da = 1/max(1, |a|): the clamp's would be 0 past the bound.
        assert_eq!(grads.wrt(a).unwrap().data(), &[0.5, 1.0, 0.25]);
    }

    #[test]
    fn the_tanh_normal_is_unchanged() {
        let mut store = ParamStore::new();
        let actor = identity_actor(&mut store, ActorDist::TanhNormal);
        let tape = Tape::new(&store);
        let raw = [0.7f32, -3.0, -2.0, 4.0];
        let dist = actor.dist(tape.constant(Tensor::from_vec(raw.to_vec(), [1, 4])));
        let softplus = |x: f32| (1.0 + x.exp()).ln();
        for d in 0..2 {
            let mean = 5.0 * (raw[d] / 5.0).tanh();
            assert!((dist.pre_tanh_mean().value().data()[d] - mean).abs() < 1e-6);
            assert!((dist.mode().value().data()[d] - mean.tanh()).abs() < 1e-6);
            let std = softplus(raw[2 + d] + 0.5) + 0.1;
            assert!((dist.std().value().data()[d] - std).abs() < 1e-5);
        }
        let noise = Tensor::from_vec(vec![0.3, -0.2], [1, 2]);
        let sample = dist.rsample(&noise);
        let ActionDist::Tanh(t) = dist else {
            panic!("a tanh-Normal actor")
        };
        assert_eq!(
            dist.neg_entropy(&sample).item(),
            t.log_prob_pre_tanh(sample.raw).item()
        );
        assert_eq!(
            sample.action.value().data(),
            sample.raw.tanh().value().data()
        );
    }

    #[test]
    fn best_of_normal_samples_takes_the_draw_nearest_the_mean() {
        let noise = [2.0, 0.0, 0.1, -0.2, -1.0, 1.0];
        let a = best_of_normal_samples(&[0.5, 0.9], &[1.0, 1.0], &noise);
        assert_eq!(a.data(), &[0.6, 0.7]);
        // Clamped to the action box.
        let a = best_of_normal_samples(&[0.5, 0.95], &[1.0, 1.0], &[0.0, 0.5]);
        assert_eq!(a.data(), &[0.5, 1.0]);
    }

    #[test]
    fn the_bounded_normal_needs_ordered_std_bounds() {
        let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let ok = DreamerConfig::load(
            "dreamerv3-cpu",
            &set(&["model.actor_dist=bounded_normal", "model.actor_min_std=0.1"]),
        );
        assert!(ok.is_ok(), "{:?}", ok.err());
        let err = DreamerConfig::load(
            "dreamerv3-cpu",
            &set(&[
                "model.actor_dist=bounded_normal",
                "model.actor_max_std=1e-5",
            ]),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("model.actor_min_std / model.actor_max_std"),
            "{err}"
        );
        let err = DreamerConfig::load("cpu", &set(&["model.actor_dist=beta"]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("actor_dist"), "{err}");
    }
}
