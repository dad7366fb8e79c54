//! The networks every learner is built from: MLPs from a config, target copies, the
//! state-action input of a critic.

use nn::layers::{
    Activation, Init, LayerNorm, LayerNormConfig, Linear, LinearConfig, Mlp, MlpConfig,
};
use nn::{ParamId, ParamStore, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A hidden activation, as written in configs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Act {
    /// tanh (CleanRL's PPO).
    #[default]
    Tanh,
    /// ReLU (SAC).
    Relu,
    /// ELU (acme's layer-norm MLPs after the first layer).
    Elu,
}

impl Act {
    /// The `nn` activation.
    pub fn activation(self) -> Activation {
        match self {
            Act::Tanh => Activation::Tanh,
            Act::Relu => Activation::Relu,
            Act::Elu => Activation::Elu,
        }
    }
}

/// An MLP `d_in → hidden… → d_out` registered under `name`, weights drawn by `init` and the last
/// layer's by `last_init` (PPO's orthogonal heads have a smaller gain), biases zero.
#[allow(clippy::too_many_arguments)]
pub fn mlp(
    store: &mut ParamStore,
    name: &str,
    d_in: usize,
    hidden: &[usize],
    d_out: usize,
    act: Act,
    (init, last_init): (Init, Init),
    rng: &mut impl Rng,
) -> Mlp {
    let net = MlpConfig {
        init,
        ..MlpConfig::new(d_in, d_out)
            .hidden(hidden)
            .activation(act.activation())
    }
    .init(store, name, rng);
    let last = net.layers.len() - 1;
    let id = net.layers[last].weight;
    let dims = store.get(id).dims().to_vec();
    store.set(id, last_init.tensor(&dims, dims[1], dims[0], rng));
    net
}

/// The input of a critic `Q(s, a)`: the observation and the action side by side.
///
/// # Shapes
/// `obs: [B, d]`, `action: [B, A]` → `[B, d + A]`.
pub fn state_action<'t>(obs: Var<'t>, action: Var<'t>) -> Var<'t> {
    nn::concat(&[obs, action])
}

/// A target network: a second copy of some parameters (`{prefix}/…` mirrored as
/// `target/{prefix}/…`), moved towards the online ones by hard copies or Polyak averaging.
#[derive(Clone, Debug)]
pub struct Target {
    /// `(online, target)` pairs.
    pairs: Vec<(ParamId, ParamId)>,
}

impl Target {
    /// Pairs every parameter named `{prefix}/…` with `target/{prefix}/…`, which the caller has
    /// registered (build the target network with the same builder under `target/{prefix}`),
    /// and copies the online values over.
    ///
    /// # Panics
    /// If a target parameter is missing or has another shape: a programming error.
    pub fn new(store: &mut ParamStore, prefix: &str) -> Self {
        let pairs = store
            .ids_with_prefix(&format!("{prefix}/"))
            .into_iter()
            .map(|online| {
                let name = format!("target/{}", store.name(online));
                let target = store
                    .id(&name)
                    .unwrap_or_else(|| panic!("target parameter `{name}` not registered"));
                assert_eq!(store.get(online).dims(), store.get(target).dims(), "{name}");
                (online, target)
            })
            .collect();
        let t = Self { pairs };
        t.hard_update(store);
        t
    }

    /// target ← online.
    pub fn hard_update(&self, store: &mut ParamStore) {
        for &(online, target) in &self.pairs {
            let v = store.get(online).clone();
            store.set(target, v);
        }
    }

    /// target ← (1 − τ)·target + τ·online.
    pub fn soft_update(&self, store: &mut ParamStore, tau: f32) {
        for &(online, target) in &self.pairs {
            let o = store.get(online).clone();
            let t = store.get_mut(target);
            for (t, o) in t.data_mut().iter_mut().zip(o.data()) {
                *t += tau * (o - *t);
            }
        }
    }
}

/// acme's `LayerNormMLP` with an output layer (D4PG's and MPO's torsos): `Linear → LayerNorm →
/// tanh`, then ELU layers over the other hidden widths, then a linear output.
#[derive(Clone, Debug)]
pub struct LayerNormMlp {
    /// The first layer.
    pub first: Linear,
    /// The normalisation after it (learnt scale and shift, ε = 1e-5 as Sonnet's).
    pub norm: LayerNorm,
    /// The other hidden layers (ELU) and the output layer.
    pub rest: Mlp,
}

impl LayerNormMlp {
    /// `d_in → hidden… → d_out` registered as `{name}/in/…`, `{name}/norm/…`, `{name}/out/…`,
    /// weights drawn by `init` and the output layer's by `last_init`.
    ///
    /// # Panics
    /// If `hidden` is empty.
    pub fn new(
        store: &mut ParamStore,
        name: &str,
        (d_in, hidden, d_out): (usize, &[usize], usize),
        (init, last_init): (Init, Init),
        rng: &mut impl Rng,
    ) -> Self {
        assert!(
            !hidden.is_empty(),
            "{name}: a LayerNorm-MLP needs a hidden layer"
        );
        let first = LinearConfig {
            init,
            ..LinearConfig::new(d_in, hidden[0])
        }
        .init(store, &format!("{name}/in"), rng);
        let norm = LayerNormConfig::new(hidden[0]).init(store, &format!("{name}/norm"));
        let out = format!("{name}/out");
        let rest = mlp(
            store,
            &out,
            hidden[0],
            &hidden[1..],
            d_out,
            Act::Elu,
            (init, last_init),
            rng,
        );
        Self { first, norm, rest }
    }

    /// Applies the network.
    ///
    /// # Shapes
    /// `x: [.., d_in]` → `[.., d_out]`.
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        self.rest
            .forward(self.norm.forward(self.first.forward(x)).tanh())
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn a_target_starts_as_a_copy_and_follows_by_polyak_steps() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let inits = (Init::GlorotUniform, Init::GlorotUniform);
        let online = mlp(&mut store, "q", 3, &[4], 1, Act::Relu, inits, &mut rng);
        let target = mlp(
            &mut store,
            "target/q",
            3,
            &[4],
            1,
            Act::Relu,
            inits,
            &mut rng,
        );
        let t = Target::new(&mut store, "q");
        let (w, tw) = (online.layers[0].weight, target.layers[0].weight);
        assert_eq!(store.get(w).data(), store.get(tw).data());
        let before = store.get(tw).clone();
        store.get_mut(w).data_mut()[0] += 1.0;
        t.soft_update(&mut store, 0.25);
        assert!((store.get(tw).data()[0] - before.data()[0] - 0.25).abs() < 1e-6);
        assert_eq!(store.get(tw).data()[1], before.data()[1]);
    }
}
