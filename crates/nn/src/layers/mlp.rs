//! Multi-layer perceptron builder.

use rand::Rng;

use super::{Activation, Init, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use crate::{ParamId, ParamStore, Var};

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
    /// The output layer's weight initialiser, when it differs from `init` (DreamerV3 zeroes its
    /// reward and critic outputs). Default none.
    pub output_init: Option<Init>,
    /// A layer norm with this ε between each hidden layer and its activation; those layers then
    /// have no bias (the norm's shift replaces it), as DreamerV3's. Default none.
    pub norm_eps: Option<f32>,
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
            output_init: None,
            norm_eps: None,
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

    /// Puts a layer norm with `eps` after each hidden layer ([`MlpConfig::norm_eps`]).
    pub fn layer_norm(mut self, eps: f32) -> Self {
        self.norm_eps = Some(eps);
        self
    }

    /// Registers `{name}/{i}/weight`, `{name}/{i}/bias` for each layer `i`, and
    /// `{name}/norm{i}/…` for each hidden layer's norm.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> Mlp {
        let mut widths = vec![self.d_input];
        widths.extend(&self.hidden);
        widths.push(self.d_output);
        let last = widths.len() - 2;
        let mut layers = Vec::with_capacity(last + 1);
        let mut norms = Vec::new();
        for (i, w) in widths.windows(2).enumerate() {
            let hidden = i < last;
            let init = match self.output_init {
                Some(out) if !hidden => out,
                _ => self.init,
            };
            layers.push(
                LinearConfig {
                    init,
                    bias: !(hidden && self.norm_eps.is_some()),
                    ..LinearConfig::new(w[0], w[1])
                }
                .init(store, &format!("{name}/{i}"), rng),
            );
            if let (Some(eps), true) = (self.norm_eps, hidden) {
                let config = LayerNormConfig {
                    eps,
                    ..LayerNormConfig::new(w[1])
                };
                norms.push(config.init(store, &format!("{name}/norm{i}")));
            }
        }
        Mlp {
            layers,
            norms,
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
    /// The norms after the hidden layers (one per hidden layer, or none).
    pub norms: Vec<LayerNorm>,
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
            if i + 1 == n {
                return self.output_activation.apply(l.forward(h));
            }
            let y = l.forward(h);
            let y = match self.norms.get(i) {
                Some(norm) => norm.forward(y),
                None => y,
            };
            self.activation.apply(y)
        })
    }

    /// Every parameter id, layer by layer (weight, bias, then the layer's norm).
    pub fn param_ids_mut(&mut self) -> Vec<&mut ParamId> {
        let mut norms = self.norms.iter_mut();
        let mut ids = Vec::new();
        for layer in &mut self.layers {
            ids.push(&mut layer.weight);
            ids.extend(layer.bias.as_mut());
            if let Some((g, b)) = norms.next().and_then(|n| n.params.as_mut()) {
                ids.push(g);
                ids.push(b);
            }
        }
        ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Tape, Tensor};
    use rand::SeedableRng;

    #[test]
    fn normed_mlp_drops_hidden_biases_and_zeroes_the_output() {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let config = MlpConfig {
            output_init: Some(Init::Zeros),
            ..MlpConfig::new(3, 2)
                .hidden(&[4, 5])
                .activation(Activation::Silu)
                .layer_norm(1e-3)
        };
        let mut mlp = config.init(&mut store, "head", &mut rng);
        // 3·4 + (4+4) + 4·5 + (5+5) + 5·2 + 2: no hidden biases, two norms, a biased output.
        assert_eq!(store.numel(), 12 + 8 + 20 + 10 + 12);
        assert_eq!(mlp.param_ids_mut().len(), 2 * 3 + 2);
        let tape = Tape::new(&store);
        let y = mlp.forward(tape.constant(Tensor::from_vec(vec![1.0, -2.0, 0.5], [1, 3])));
        assert_eq!(y.value().data(), &[0.0, 0.0], "a zero output layer");
        // Each hidden layer's output is normalised before its activation: a non-zero weight on
        // the output reads a SiLU of a unit-variance row.
        let mut w = vec![0.0; 10];
        w[0] = 1.0;
        store.set(mlp.layers[2].weight, Tensor::from_vec(w, [2, 5]));
        let tape = Tape::new(&store);
        let x = tape.constant(Tensor::from_vec(vec![1.0, -2.0, 0.5], [1, 3]));
        let h0 = mlp
            .activation
            .apply(mlp.norms[0].forward(mlp.layers[0].forward(x)));
        let h = mlp.norms[1].forward(mlp.layers[1].forward(h0));
        let want = h.value().data()[0];
        let want = want / (1.0 + (-want).exp());
        let y = mlp.forward(x);
        // The output layer's product rounds its inputs to bf16 under `NN_COMPUTE=bf16`.
        let tol = 1e-2 * want.abs().max(1.0);
        assert!((y.value().data()[0] - want).abs() < tol);
    }
}
