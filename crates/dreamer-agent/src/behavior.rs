//! Behaviour learning in imagination (DreamerV1, algorithms.md §2).
//!
//! From every posterior state of the batch (gradient stopped), the actor drives the prior for
//! `H` steps. With imagined rewards `r`, discounts `γ` (the pcont head's mean) and values `v`:
//!
//! - λ-return, backwards from the bootstrap `V_{H−1} = v_{H−1}`:
//!   `V_t = r_t + γ_t·((1 − λ)·v_{t+1} + λ·V_{t+1})` for `t < H − 1`;
//! - weights `w_t = sg(Π_{k<t} γ_k)`, `w_0 = 1`;
//! - actor: `L_π = −mean(w_t·V_t)`, its gradient flowing back through the dynamics into the
//!   reparameterised actions (only the actor's parameters are updated by it);
//! - value: `L_v = −mean(w_t·ln N(sg(V_t); v(sg(s_t)), 1))`.

use nn::dist::{Normal, TanhNormal};
use nn::layers::Mlp;
use nn::{concat_rows, ParamStore, Tensor, Var};
use rand::Rng;
use rssm::{Latent, State};

use crate::networks::{dense_head, unit_normal_log_prob};
use crate::world_model::WorldModel;
use crate::DreamerConfig;

/// The tanh-Normal actor: `mean = s·tanh(μ/s)`, `std = softplus(σ + softplus⁻¹(init)) + min`.
#[derive(Clone, Debug)]
pub struct Actor {
    /// Feature → `[μ, σ]` (`2·2`).
    pub net: Mlp,
    /// `s`.
    pub mean_scale: f32,
    /// `softplus⁻¹(init_std)`.
    pub raw_init_std: f32,
    /// Floor of the std.
    pub min_std: f32,
}

impl Actor {
    /// The action distribution at `feature`.
    ///
    /// # Shapes
    /// `feature: [N, F]` → a distribution over `[N, 2]`.
    pub fn dist<'t>(&self, feature: Var<'t>) -> TanhNormal<'t> {
        let out = self.net.forward(feature);
        let s = self.mean_scale;
        let mean = (out.slice_last(0, 2) * (1.0 / s)).tanh() * s;
        let std = (out.slice_last(2, 2) + self.raw_init_std).softplus() + self.min_std;
        TanhNormal::new(mean, std)
    }
}

/// Actor and value.
#[derive(Clone, Debug)]
pub struct Behavior {
    /// The policy.
    pub actor: Actor,
    /// Feature → value.
    pub value: Mlp,
    /// Imagination horizon `H`.
    pub horizon: usize,
    /// λ.
    pub lambda: f32,
    /// At most this many imagination starts (0 = every posterior state).
    pub max_starts: usize,
}

/// The two behaviour losses and a summary.
pub struct BehaviorLoss<'t> {
    /// `L_π`.
    pub actor: Var<'t>,
    /// `L_v`.
    pub value: Var<'t>,
    /// Mean imagined λ-return (for the logs).
    pub mean_return: f32,
}

impl Behavior {
    /// Registers `actor/` and `value/`.
    pub fn new(
        config: &DreamerConfig,
        feature: usize,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let m = &config.model;
        let init = m.actor_init_std;
        Behavior {
            actor: Actor {
                net: dense_head("actor", feature, m.units, m.actor_layers, 4, store, rng),
                mean_scale: m.actor_mean_scale,
                raw_init_std: (init.exp() - 1.0).ln(),
                min_std: m.actor_min_std,
            },
            value: dense_head("value", feature, m.units, m.value_layers, 1, store, rng),
            horizon: config.train.horizon,
            lambda: config.train.lambda,
            max_starts: config.train.imag_starts,
        }
    }

    /// Imagines `H` steps from `start` (whose gradient is stopped here) and returns the losses.
    pub fn loss<'t>(
        &self,
        wm: &WorldModel,
        start: &State<'t>,
        rng: &mut impl Rng,
    ) -> BehaviorLoss<'t> {
        let start = select_starts(start, self.max_starts);
        let n = start.deter.dims()[0];
        let h = self.horizon.max(2);
        // Drawn up front: imagine() holds the generator while the policy callback runs.
        let noise: Vec<Tensor> = (0..h).map(|_| Tensor::randn([n, 2], 1.0, rng)).collect();
        let states = wm.rssm.imagine(
            &start,
            h,
            |k, s| self.actor.dist(s.feature().detach()).rsample(&noise[k]).0,
            rng,
        );
        let feats = concat_rows(&states.iter().map(|s| s.feature()).collect::<Vec<_>>());
        let reward = wm.reward.forward(feats);
        let discount = wm.discount(feats);
        let value = self.value.forward(feats);
        let at = |v: Var<'t>, t: usize| v.slice_rows(t * n, n);

        let steps = |v: Var<'t>| (0..h).map(|t| at(v, t)).collect::<Vec<_>>();
        let returns = lambda_returns(&steps(reward), &steps(discount), &steps(value), self.lambda);
        let tape = start.deter.tape();
        let weights = tape.constant(discount_weights(&discount.value(), h, n));
        let ret = concat_rows(&returns);
        let actor = -(weights * ret).mean();

        let value_pred = self
            .value
            .forward(feats.detach().slice_rows(0, (h - 1) * n));
        let per_row = unit_normal_log_prob(value_pred, ret.detach());
        let value_loss = -(weights.reshape([(h - 1) * n]) * per_row).mean();
        let mean_return = ret.value().data().iter().sum::<f32>() / ((h - 1) * n) as f32;
        BehaviorLoss {
            actor,
            value: value_loss,
            mean_return,
        }
    }
}

/// DreamerV1's λ-returns `V_t`, `t < H − 1`, from per-step `[N, 1]` rewards, discounts and
/// values (`H` of each), bootstrapped with `v_{H−1}`:
/// `V_t = r_t + γ_t·((1 − λ)·v_{t+1} + λ·V_{t+1})`, `V_{H−1} = v_{H−1}`.
pub fn lambda_returns<'t>(
    reward: &[Var<'t>],
    discount: &[Var<'t>],
    value: &[Var<'t>],
    lambda: f32,
) -> Vec<Var<'t>> {
    let h = value.len();
    let mut next = value[h - 1];
    let mut out = vec![next; h - 1];
    for t in (0..h - 1).rev() {
        next = reward[t] + discount[t] * (value[t + 1] * (1.0 - lambda) + next * lambda);
        out[t] = next;
    }
    out
}

/// `w_t = Π_{k<t} γ_k` for `t < H − 1` (`w_0 = 1`) from time-major discounts `[H·N, 1]`, as a
/// constant `[(H − 1)·N, 1]` (the gradient is stopped).
pub fn discount_weights(discount: &Tensor, h: usize, n: usize) -> Tensor {
    let g = discount.data();
    let mut w = vec![1.0f32; (h - 1) * n];
    for t in 1..h - 1 {
        for i in 0..n {
            w[t * n + i] = w[(t - 1) * n + i] * g[(t - 1) * n + i];
        }
    }
    Tensor::from_vec(w, [(h - 1) * n, 1])
}

/// The imagination starts: `state`'s rows with their gradient stopped, thinned to at most
/// `max` rows (0 = all) by taking every `⌈N / max⌉`-th row. Rows are time-major (`t·B + b`),
/// so a stride that is not a multiple of `B` still visits every sequence.
pub fn select_starts<'t>(state: &State<'t>, max: usize) -> State<'t> {
    let g = state.dist.gaussian();
    let n = state.deter.dims()[0];
    if max == 0 || n <= max {
        return State {
            deter: state.deter.detach(),
            stoch: state.stoch.detach(),
            dist: Latent::Gaussian(Normal::new(g.mean.detach(), g.std.detach())),
        };
    }
    let stride = n.div_ceil(max);
    let rows: Vec<usize> = (0..n).step_by(stride).collect();
    let tape = state.deter.tape();
    let pick = |v: Var<'t>| {
        let t = v.value();
        let w = t.dims()[1];
        let mut out = Vec::with_capacity(rows.len() * w);
        for &r in &rows {
            out.extend_from_slice(&t.data()[r * w..(r + 1) * w]);
        }
        tape.constant(Tensor::from_vec(out, [rows.len(), w]))
    };
    State {
        deter: pick(state.deter),
        stoch: pick(state.stoch),
        dist: Latent::Gaussian(Normal::new(pick(g.mean), pick(g.std))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> serde_json::Value {
        let text = include_str!("../tests/fixtures/behavior.json");
        serde_json::from_str(text).unwrap()
    }

    fn floats(v: &serde_json::Value, key: &str) -> Vec<f32> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect()
    }

    #[test]
    fn lambda_returns_weights_and_actor_loss_match_numpy() {
        let f = fixture();
        let (h, n) = (
            f["H"].as_u64().unwrap() as usize,
            f["N"].as_u64().unwrap() as usize,
        );
        let store = nn::ParamStore::new();
        let tape = nn::Tape::new(&store);
        let per_step = |key: &str| -> Vec<Var<'_>> {
            let d = floats(&f, key);
            (0..h)
                .map(|t| tape.constant(Tensor::from_slice(&d[t * n..(t + 1) * n], [n, 1])))
                .collect()
        };
        let lambda = f["lambda"].as_f64().unwrap() as f32;
        let ret = lambda_returns(
            &per_step("reward"),
            &per_step("discount"),
            &per_step("value"),
            lambda,
        );
        let got: Vec<f32> = ret.iter().flat_map(|v| v.value().data().to_vec()).collect();
        for (g, w) in got.iter().zip(floats(&f, "returns")) {
            assert!((g - w).abs() < 1e-4, "return {g} vs {w}");
        }
        let disc = Tensor::from_vec(floats(&f, "discount"), [h * n, 1]);
        let weights = discount_weights(&disc, h, n);
        for (g, w) in weights.data().iter().zip(floats(&f, "weights")) {
            assert!((g - w).abs() < 1e-5, "weight {g} vs {w}");
        }
        let loss = -(tape.constant(weights) * concat_rows(&ret)).mean();
        let want = f["actor_loss"].as_f64().unwrap() as f32;
        assert!(
            (loss.item() - want).abs() < 1e-4,
            "{} vs {want}",
            loss.item()
        );
    }

    #[test]
    fn actor_head_transform_matches_numpy() {
        use rand::SeedableRng;
        let f = fixture();
        let n = f["N"].as_u64().unwrap() as usize;
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        // A head whose output is its input: one 4 → 4 identity layer.
        let mut net = dense_head("actor", 4, 4, 0, 4, &mut store, &mut rng);
        let w = net.layers[0].weight;
        let mut eye = vec![0.0; 16];
        for i in 0..4 {
            eye[i * 5] = 1.0;
        }
        store.set(w, Tensor::from_vec(eye, [4, 4]));
        net.layers[0].bias = None;
        let actor = Actor {
            net,
            mean_scale: 5.0,
            raw_init_std: (5.0f32.exp() - 1.0).ln(),
            min_std: 1e-4,
        };
        let tape = nn::Tape::new(&store);
        let dist = actor.dist(tape.constant(Tensor::from_vec(floats(&f, "actor_raw"), [n, 4])));
        for (g, w) in dist
            .base
            .mean
            .value()
            .data()
            .iter()
            .zip(floats(&f, "actor_mean"))
        {
            assert!((g - w).abs() < 1e-5, "mean {g} vs {w}");
        }
        for (g, w) in dist
            .base
            .std
            .value()
            .data()
            .iter()
            .zip(floats(&f, "actor_std"))
        {
            assert!((g - w).abs() < 1e-4, "std {g} vs {w}");
        }
    }
}
