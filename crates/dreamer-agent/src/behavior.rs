//! Behaviour learning in imagination (DreamerV1, docs/reference/algorithms.md §2).
//!
//! From the batch's non-terminal posterior states (gradient stopped; a random subset of at most
//! `train.imag_starts`), the actor drives the prior for `H` steps. With imagined rewards `r`,
//! discounts `γ` (the pcont head's mean) and values `v`:
//!
//! - λ-return, backwards from the bootstrap `V_{H−1} = v_{H−1}`:
//!   `V_t = r_t + γ_t·((1 − λ)·v_{t+1} + λ·V_{t+1})` for `t < H − 1`;
//! - weights `w_t = sg(Π_{k<t} γ_k)`, `w_0 = 1`;
//! - actor: `L_π = −mean(w_t·(V_t + η·H_t))`, its gradient flowing back through the dynamics
//!   into the reparameterised actions (only the actor's parameters are updated by it); `H_t` is
//!   the one-sample entropy estimate `−ln π(a_t|s_t)` (the bounded Normal's exact entropy with
//!   `model.actor_dist = "bounded_normal"`, [`crate::actor`]) and `η = train.actor_entropy` (0 in
//!   DreamerV1); with `train.actor_mean_reg = c > 0` the penalty `c·mean(μ²)` on the pre-tanh
//!   means is added (divided by the return scale `S` below when
//!   `train.actor_mean_reg_scale = "return_scale"`);
//! - value: `L_v = −mean(w_t·ln p_v(sg(V_t) | sg(s_t)))`, `p_v` a unit Normal on the value head's
//!   mean or its two-hot distribution ([`crate::scalar_head`]);
//! - with `train.slow_value_every > 0` and `train.slow_value_bootstrap` the `v` inside `V_t` is a
//!   slow critic's ([`crate::slow_value`], DreamerV2), not the value network being trained;
//!   with `train.slow_value_reg = β > 0` the value loss adds
//!   `−β·mean(w_t·ln p_v(v_slow(s_t) | sg(s_t)))` (DreamerV3's slow-critic regulariser);
//! - with `train.return_norm = "percentile"` (DreamerV3, [`crate::return_norm`]) the actor
//!   maximises the scaled advantage `(V_t − v_t)/S` instead of `V_t`:
//!   `L_π = −mean(w_t·((V_t − v_t)/S + η·H_t))`, both terms differentiable through the
//!   dynamics (the 2023 release's backprop objective).
//!
//! The named terms ([`Terms`]) and their scales, summed in this order:
//!
//! | loss | term | what | scale |
//! |---|---|---|---|
//! | actor | `actor/objective` | `−mean(w_t·(V_t + η·H_t))` (or the advantage form) | 1 |
//! | actor | `actor/mean_reg` | `mean(μ²)`, where `train.actor_mean_reg > 0` | `c` (÷ `S` under `return_scale`) |
//! | value | `value/regress` | `−mean(w_t·ln p_v(sg(V_t) \| sg(s_t)))` | 1 |
//! | value | `value/slowreg` | `−mean(w_t·ln p_v(v_slow(s_t) \| sg(s_t)))`, where `train.slow_value_reg > 0` | `β` |
//!
//! The entropy bonus stays inside `actor/objective`, weighed by `η` per step before the mean:
//! split into a term of its own, the two means would be summed in another f32 order than every
//! run so far was trained with. `diag/actor_entropy` logs the mean entropy estimate.

use nn::{concat_rows, ParamStore, Tensor, Var};
use rand::Rng;
use rssm::State;

use crate::actor::{ActionSample, Actor};
use crate::losses::{ScaleKeysError, Scales, Terms};
use crate::networks::dense_head;
use crate::return_norm::{ReturnNormalizer, ReturnScale};
use crate::scalar_head::ScalarHead;
use crate::slow_value::SlowValue;
use crate::world_model::WorldModel;
use crate::{DreamerConfig, MeanRegScale, ReturnNorm};

/// Actor and value.
#[derive(Clone, Debug)]
pub struct Behavior {
    /// The policy.
    pub actor: Actor,
    /// Feature → value.
    pub value: ScalarHead,
    /// Imagination horizon `H`.
    pub horizon: usize,
    /// λ.
    pub lambda: f32,
    /// At most this many imagination starts (0 = every posterior state).
    pub max_starts: usize,
    /// Weight `η` of the actor's entropy bonus.
    pub entropy: f32,
    /// Whether the penalty on the pre-tanh means follows the return scale.
    pub mean_reg_scale: MeanRegScale,
    /// The slow critic, when `train.slow_value_every > 0`.
    pub slow: Option<SlowValue>,
    /// Whether the λ-returns bootstrap from the slow critic.
    pub slow_bootstrap: bool,
    /// The scales of the actor's terms (the module's docs): `actor/mean_reg`'s is the weight `c`
    /// of the penalty `c·mean(μ²)`, divided by the return scale per update where
    /// `train.actor_mean_reg_scale` says so.
    pub actor_scales: Scales,
    /// The scales of the value's terms: `value/slowreg`'s is the weight of the regulariser
    /// towards the slow critic.
    pub value_scales: Scales,
    /// The percentile scaling of the returns, when `train.return_norm = "percentile"`.
    pub return_norm: Option<ReturnNormalizer>,
}

/// The two behaviour losses and a summary.
pub struct BehaviorLoss<'t> {
    /// `L_π`: `actor_terms` weighed by [`Behavior::actor_scales`].
    pub actor: Var<'t>,
    /// The actor's named terms.
    pub actor_terms: Terms<'t>,
    /// `L_v`: `value_terms` weighed by [`Behavior::value_scales`].
    pub value: Var<'t>,
    /// The value's named terms.
    pub value_terms: Terms<'t>,
    /// Mean imagined λ-return over all steps (for the logs).
    pub mean_return: f32,
    /// Mean entropy term `H` of the imagined actions (the one-sample `−ln π(a|s)`, or the
    /// bounded Normal's exact entropy).
    pub entropy: f32,
    /// The batch rows imagination started from.
    pub start_rows: Vec<usize>,
    /// The λ-return of the first imagined step from each start (`[n]`, the model's units): the
    /// imagined counterpart of the return that followed the start in the replay.
    pub start_returns: Vec<f32>,
    /// The return normaliser's step on this batch (commit it after the update).
    pub return_scale: Option<ReturnScale>,
    /// The actor at the starts: mean over starts of the pre-tanh mean and of the std,
    /// `[motor, steering]` each.
    pub actor_mean: [f32; 2],
    /// See [`BehaviorLoss::actor_mean`].
    pub actor_std: [f32; 2],
}

impl Behavior {
    /// Registers `actor/`, `value/` and, where configured, `slow_value/` and `return_norm/`.
    pub fn new(
        config: &DreamerConfig,
        feature: usize,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let (m, heads) = (&config.model, &config.heads);
        let init = m.actor_init_std;
        let t = &config.train;
        let value_shape = (feature, m.units, m.value_layers);
        let value = ScalarHead::new("value", value_shape, heads.value, heads, store, rng);
        let actor_shape = (feature, m.units, m.actor_layers, 4);
        let actor_net = dense_head("actor", actor_shape, (heads, false), store, rng);
        let slow = (t.slow_value_every > 0)
            .then(|| SlowValue::new(&value, t.slow_value_every, t.slow_value_fraction, store));
        let return_norm = match t.return_norm {
            ReturnNorm::None => None,
            ReturnNorm::Percentile => Some(ReturnNormalizer::new(
                t.return_norm_decay,
                t.return_norm_limit,
                store,
            )),
        };
        let mut actor_scales = Scales::from([("actor/objective", 1.0)]);
        // A zero weight leaves the term out, as the loss did before it had named terms (an
        // added `0·x` would still carry a non-finite `x` into the loss).
        if t.actor_mean_reg > 0.0 {
            actor_scales.insert("actor/mean_reg", t.actor_mean_reg);
        }
        let mut value_scales = Scales::from([("value/regress", 1.0)]);
        if slow.is_some() && t.slow_value_reg > 0.0 {
            value_scales.insert("value/slowreg", t.slow_value_reg);
        }
        Behavior {
            actor_scales,
            value_scales,
            actor: Actor {
                net: actor_net,
                kind: m.actor_dist,
                mean_scale: m.actor_mean_scale,
                raw_init_std: (init.exp() - 1.0).ln(),
                min_std: m.actor_min_std,
                max_std: m.actor_max_std,
            },
            value,
            slow,
            slow_bootstrap: t.slow_value_bootstrap,
            return_norm,
            horizon: config.train.horizon,
            lambda: config.train.lambda,
            max_starts: config.train.imag_starts,
            entropy: config.train.actor_entropy,
            mean_reg_scale: config.train.actor_mean_reg_scale,
        }
    }

    /// Imagines `H` steps from the rows of `start` marked in `live` (their gradient is stopped
    /// here) and returns the losses.
    ///
    /// # Errors
    /// [`ScaleKeysError`] when a loss's terms and its scales differ.
    pub fn loss<'t>(
        &self,
        wm: &WorldModel,
        start: &State<'t>,
        live: &[bool],
        rng: &mut impl Rng,
    ) -> Result<BehaviorLoss<'t>, ScaleKeysError> {
        let (start, start_rows) = select_starts(start, live, self.max_starts, rng);
        let n = start.deter.dims()[0];
        let h = self.horizon.max(2);
        // Drawn up front: imagine() holds the generator while the policy callback runs.
        let noise: Vec<Tensor> = (0..h).map(|_| Tensor::randn([n, 2], 1.0, rng)).collect();
        let mut at_start = None;
        // −H at the actions taken at the weighted steps k < H − 1 (ln π(a_k | s_k) for the
        // tanh-Normal).
        let mut log_probs = Vec::with_capacity(h - 1);
        let mut means = Vec::with_capacity(h - 1);
        let states = wm.rssm.imagine(
            &start,
            h,
            |k, s| {
                let dist = self.actor.dist(s.feature().detach());
                if k == 0 {
                    at_start = Some((dist.pre_tanh_mean().value(), dist.std().value()));
                }
                let sample: ActionSample = dist.rsample(&noise[k]);
                if k + 1 < h {
                    log_probs.push(dist.neg_entropy(&sample).reshape([n, 1]));
                    means.push(dist.pre_tanh_mean());
                }
                sample.action
            },
            rng,
        );
        let (mean_t, std_t) = at_start.expect("the horizon is at least 2");
        let column_means = |t: &Tensor| {
            let mut m = [0.0f32; 2];
            for row in t.data().chunks_exact(2) {
                m[0] += row[0];
                m[1] += row[1];
            }
            m.map(|v| v / n as f32)
        };
        let feats = concat_rows(&states.iter().map(|s| s.feature()).collect::<Vec<_>>());
        let reward = wm.reward.predict(feats);
        let discount = wm.discount(feats);
        // The bootstrap values: the slow critic's where it bootstraps (DreamerV2).
        let value = match &self.slow {
            Some(slow) if self.slow_bootstrap => slow.head.predict(feats),
            _ => self.value.predict(feats),
        };
        let at = |v: Var<'t>, t: usize| v.slice_rows(t * n, n);

        let steps = |v: Var<'t>| (0..h).map(|t| at(v, t)).collect::<Vec<_>>();
        let returns = lambda_returns(&steps(reward), &steps(discount), &steps(value), self.lambda);
        let tape = start.deter.tape();
        let weights = tape.constant(discount_weights(&discount.value(), h, n));
        let ret = concat_rows(&returns);
        let log_prob = concat_rows(&log_probs);
        let ret_values = ret.value();
        let return_scale = self
            .return_norm
            .as_ref()
            .and_then(|norm| norm.step(tape.store(), ret_values.data()));
        // What the actor maximises: V^λ (DreamerV1, V2) or the advantage (V^λ − v)/S
        // (DreamerV3's percentile normalisation; a NaN return leaves it unscaled, and the
        // divergence check then names the actor's loss).
        let objective = match return_scale {
            Some(s) => (ret - value.slice_rows(0, (h - 1) * n)) * (1.0 / s.scale),
            None => ret,
        };
        // L_π = −mean(w·(objective + η·H)), with H the one-sample estimate −ln π(a|s) (or the
        // bounded Normal's exact entropy)
        // (DreamerV2's entropy bonus; η = 0 is DreamerV1). The tanh's change of variables is
        // in ln π, so the bonus also pushes back against saturated actions.
        let mut actor_terms = Terms::new("actor");
        actor_terms.push(
            "actor/objective",
            -(weights * (objective - log_prob * self.entropy)).mean(),
        );
        let mut actor_scales = self.actor_scales.clone();
        if let Some(c) = actor_scales.get_mut("actor/mean_reg") {
            // c·mean(μ²): holds the pre-tanh means where tanh still has a gradient, so an action
            // the model is indifferent about cannot drift into saturation and stay there.
            // Under percentile normalisation it can be divided by S as the objective is
            // (`train.actor_mean_reg_scale`).
            let mu = concat_rows(&means);
            *c *= self
                .mean_reg_scale
                .factor(return_scale.as_ref().map(|s| s.scale));
            actor_terms.push("actor/mean_reg", (mu * mu).mean());
        }
        let actor = actor_terms.total(&actor_scales)?;
        let entropy = -log_prob.value().data().iter().sum::<f32>() / ((h - 1) * n) as f32;

        let weighted_rows = feats.detach().slice_rows(0, (h - 1) * n);
        let value_out = self.value.forward(weighted_rows);
        let row_weights = weights.reshape([(h - 1) * n]);
        let per_row = self.value.log_prob(value_out, ret_values.data());
        let mut value_terms = Terms::new("value");
        value_terms.push("value/regress", -(row_weights * per_row).mean());
        if let (Some(slow), true) = (&self.slow, self.value_scales.contains_key("value/slowreg")) {
            let slow_mean = slow.head.predict(weighted_rows).value();
            let per_row = self.value.log_prob(value_out, slow_mean.data());
            value_terms.push("value/slowreg", -(row_weights * per_row).mean());
        }
        let value = value_terms.total(&self.value_scales)?;
        let mean_return = ret_values.data().iter().sum::<f32>() / ((h - 1) * n) as f32;
        Ok(BehaviorLoss {
            actor,
            actor_terms,
            value,
            value_terms,
            mean_return,
            entropy,
            start_rows,
            start_returns: returns[0].value().data().to_vec(),
            return_scale,
            actor_mean: column_means(&mean_t),
            actor_std: column_means(&std_t),
        })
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

/// The imagination starts: the rows of `state` marked in `live` (not terminal, not absorbing)
/// with their gradient stopped, at most `max` of them (0 = all), a random subset drawn from `rng`
/// and kept in row order. Returns the states and their row indices.
///
/// Rows are time-major (`t·B + b`); a random subset draws from every sequence alike (an even
/// stride over the rows does not: with `B` even, a stride of 2 only ever picks even `b`).
/// Where no row is live (a batch of crashes), every row starts.
pub fn select_starts<'t>(
    state: &State<'t>,
    live: &[bool],
    max: usize,
    rng: &mut impl Rng,
) -> (State<'t>, Vec<usize>) {
    let n = state.deter.dims()[0];
    assert_eq!(live.len(), n, "select_starts: one flag per row");
    let mut rows: Vec<usize> = (0..n).filter(|&r| live[r]).collect();
    if rows.is_empty() {
        rows = (0..n).collect();
    }
    if max > 0 && rows.len() > max {
        let mut keep: Vec<usize> = rand::seq::index::sample(rng, rows.len(), max)
            .into_iter()
            .map(|i| rows[i])
            .collect();
        keep.sort_unstable();
        rows = keep;
    }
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
    let picked = State {
        deter: pick(state.deter),
        stoch: pick(state.stoch),
        dist: state.dist.map(pick),
    };
    (picked, rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::dist::Normal;
    use rssm::Latent;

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

    /// Regression: starts were every `⌈N/max⌉`-th row; with `B = 16` and 256 of 512 rows that
    /// is every other row, so only even sequences ever started imagination.
    #[test]
    fn imagination_starts_reach_every_sequence_and_skip_terminal_rows() {
        use rand::SeedableRng;
        let (t_len, b) = (32, 16);
        let n = t_len * b;
        let store = ParamStore::new();
        let tape = nn::Tape::new(&store);
        let rows = |w: usize| {
            let data: Vec<f32> = (0..n * w).map(|i| (i / w) as f32).collect();
            tape.constant(Tensor::from_vec(data, [n, w]))
        };
        let state = State {
            deter: rows(3),
            stoch: rows(2),
            dist: Latent::Gaussian(Normal::new(rows(2), rows(2))),
        };
        // Sequence 5 crashes at step 20 and is absorbing after it.
        let live: Vec<bool> = (0..n).map(|r| !(r % b == 5 && r / b >= 20)).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (picked, idx) = select_starts(&state, &live, 256, &mut rng);
        assert_eq!(idx.len(), 256);
        assert_eq!(picked.deter.dims(), &[256, 3]);
        let mut seen = [false; 16];
        for (k, &r) in idx.iter().enumerate() {
            assert!(live[r], "row {r} is terminal");
            assert_eq!(picked.deter.value().data()[k * 3], r as f32);
            seen[r % b] = true;
        }
        assert!(seen.iter().all(|&s| s), "sequences never started: {seen:?}");
        let (_, again) = select_starts(&state, &live, 256, &mut rng);
        assert_ne!(idx, again, "a fresh subset each update");
        let (all, idx) = select_starts(&state, &live, 0, &mut rng);
        assert_eq!(idx.len(), n - 12);
        assert_eq!(all.stoch.dims(), &[n - 12, 2]);
    }

    #[test]
    fn actor_head_transform_matches_numpy() {
        use rand::SeedableRng;
        let f = fixture();
        let n = f["N"].as_u64().unwrap() as usize;
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        // A head whose output is its input: one 4 → 4 identity layer.
        let style = (&crate::HeadsConfig::default(), false);
        let mut net = dense_head("actor", (4, 4, 0, 4), style, &mut store, &mut rng);
        let w = net.layers[0].weight;
        let mut eye = vec![0.0; 16];
        for i in 0..4 {
            eye[i * 5] = 1.0;
        }
        store.set(w, Tensor::from_vec(eye, [4, 4]));
        net.layers[0].bias = None;
        let actor = Actor {
            net,
            kind: crate::actor::ActorDist::TanhNormal,
            mean_scale: 5.0,
            raw_init_std: (5.0f32.exp() - 1.0).ln(),
            min_std: 1e-4,
            max_std: 1.0,
        };
        let tape = nn::Tape::new(&store);
        let dist = actor.dist(tape.constant(Tensor::from_vec(floats(&f, "actor_raw"), [n, 4])));
        for (g, w) in dist
            .pre_tanh_mean()
            .value()
            .data()
            .iter()
            .zip(floats(&f, "actor_mean"))
        {
            assert!((g - w).abs() < 1e-5, "mean {g} vs {w}");
        }
        for (g, w) in dist
            .std()
            .value()
            .data()
            .iter()
            .zip(floats(&f, "actor_std"))
        {
            assert!((g - w).abs() < 1e-4, "std {g} vs {w}");
        }
    }
}
