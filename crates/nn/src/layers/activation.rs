//! Activation functions selectable by configuration.

use crate::Var;

/// An elementwise activation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Activation {
    /// Identity.
    #[default]
    None,
    /// `max(x, 0)`.
    Relu,
    /// ELU with α = 1 (DreamerV1's dense and RSSM layers).
    Elu,
    /// `tanh`.
    Tanh,
    /// Logistic sigmoid.
    Sigmoid,
    /// Leaky ReLU with the given negative slope.
    LeakyRelu(f32),
    /// `ln(1 + eˣ)`.
    Softplus,
    /// `x·σ(x)` (DreamerV3's dense and RSSM layers).
    Silu,
}

impl Activation {
    /// Applies the activation.
    pub fn apply<'t>(self, x: Var<'t>) -> Var<'t> {
        match self {
            Activation::None => x,
            Activation::Relu => x.relu(),
            Activation::Elu => x.elu(),
            Activation::Tanh => x.tanh(),
            Activation::Sigmoid => x.sigmoid(),
            Activation::LeakyRelu(s) => x.leaky_relu(s),
            Activation::Softplus => x.softplus(),
            Activation::Silu => x.silu(),
        }
    }
}
