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

        // λ-returns over the first H − 1 steps.
        let mut next = at(value, h - 1);
        let mut returns = vec![next; h - 1];
        for t in (0..h - 1).rev() {
            let (r, g) = (at(reward, t), at(discount, t));
            let v1 = at(value, t + 1);
            next = r + g * (v1 * (1.0 - self.lambda) + next * self.lambda);
            returns[t] = next;
        }
        // w_t = Π_{k<t} γ_k, stopped.
        let g = discount.value();
        let mut w = vec![1.0f32; (h - 1) * n];
        for t in 1..h - 1 {
            for i in 0..n {
                w[t * n + i] = w[(t - 1) * n + i] * g.data()[(t - 1) * n + i];
            }
        }
        let tape = start.deter.tape();
        let weights = tape.constant(Tensor::from_vec(w, [(h - 1) * n, 1]));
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
