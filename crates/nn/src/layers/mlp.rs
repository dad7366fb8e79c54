//! Multi-layer perceptron builder.

use rand::Rng;

use super::{Activation, Init, Linear, LinearConfig};
use crate::{ParamStore, Var};

/// Configuration of an [`Mlp`]: `d_input → hidden… → d_output`.
#[derive(Clone, Debug)]
pub struct MlpConfig {
    /// Input features.
    pub d_input: usize,
    /// Widths of the hidden layers.
    pub hidden: Vec<usize>,
    /// Output features.
    pub d_output: usize,
    /// Activation after each hidden layer. Default ELU (DreamerV1).
    pub activation: Activation,
    /// Activation after the last layer. Default none.
    pub output_activation: Activation,
    /// Weight initialiser. Default Glorot uniform.
    pub init: Init,
}

impl MlpConfig {
    /// An MLP without hidden layers; add them with [`MlpConfig::hidden`].
    pub fn new(d_input: usize, d_output: usize) -> Self {
        MlpConfig {
            d_input,
            hidden: Vec::new(),
            d_output,
            activation: Activation::Elu,
            output_activation: Activation::None,
            init: Init::GlorotUniform,
        }
    }

    /// Sets the hidden widths, e.g. `&[400; 4]`.
    pub fn hidden(mut self, widths: &[usize]) -> Self {
        self.hidden = widths.to_vec();
        self
    }

    /// Sets the hidden activation.
    pub fn activation(mut self, a: Activation) -> Self {
        self.activation = a;
        self
    }

    /// Registers `{name}/{i}/weight`, `{name}/{i}/bias` for each layer `i`.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> Mlp {
        let mut widths = vec![self.d_input];
        widths.extend(&self.hidden);
        widths.push(self.d_output);
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                LinearConfig {
                    init: self.init,
                    ..LinearConfig::new(w[0], w[1])
                }
                .init(store, &format!("{name}/{i}"), rng)
            })
            .collect();
        Mlp {
            layers,
            activation: self.activation,
            output_activation: self.output_activation,
        }
    }
}

/// A stack of dense layers.
#[derive(Clone, Debug)]
pub struct Mlp {
    /// The layers, input first.
    pub layers: Vec<Linear>,
    /// Hidden activation.
    pub activation: Activation,
    /// Output activation.
    pub output_activation: Activation,
}

impl Mlp {
    /// Applies the MLP.
    ///
    /// # Shapes
    /// `x: [.., d_input]` → `[.., d_output]`.
    ///
    /// # Panics
    /// If the last axis of `x` is not `d_input`.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        let n = self.layers.len();
        self.layers.iter().enumerate().fold(x, |h, (i, l)| {
            let a = if i + 1 == n {
                self.output_activation
            } else {
                self.activation
            };
            a.apply(l.forward(h))
        })
    }
}
