//! The networks every learner is built from: MLPs from a config, the state-action input of a
//! critic (target copies are `nn::optim::Target`).

use nn::layers::{
    Activation, Init, LayerNorm, LayerNormConfig, Linear, LinearConfig, Mlp, MlpConfig,
};
use nn::{ParamStore, Var};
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
    /// SiLU, `x·σ(x)` (MBPO's "swish" dynamics model).
    Silu,
}

impl Act {
    /// The `nn` activation.
    pub fn activation(self) -> Activation {
        match self {
            Act::Tanh => Activation::Tanh,
            Act::Relu => Activation::Relu,
            Act::Elu => Activation::Elu,
            Act::Silu => Activation::Silu,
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
