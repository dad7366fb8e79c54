//! Dense layer `y = x·Wᵀ + b`.

use rand::Rng;

use super::Init;
use crate::{ParamId, ParamStore, Var};

/// Configuration of a [`Linear`] layer.
#[derive(Clone, Copy, Debug)]
pub struct LinearConfig {
    /// Input features.
    pub d_input: usize,
    /// Output features.
    pub d_output: usize,
    /// Whether there is a bias. Default true.
    pub bias: bool,
    /// Weight initialiser. Default Glorot uniform; the bias starts at zero.
    pub init: Init,
}

impl LinearConfig {
    /// `d_input → d_output` with bias and Glorot init.
    pub fn new(d_input: usize, d_output: usize) -> Self {
        LinearConfig {
            d_input,
            d_output,
            bias: true,
            init: Init::GlorotUniform,
        }
    }

    /// Registers `{name}/weight` (`[d_output, d_input]`) and `{name}/bias` in `store`.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> Linear {
        let w = self.init.tensor(
            &[self.d_output, self.d_input],
            self.d_input,
            self.d_output,
            rng,
        );
        let weight = store.add(format!("{name}/weight"), w);
        let bias = self.bias.then(|| {
            let b = match self.init {
                Init::TorchDefault => {
                    Init::TorchDefault.tensor(&[self.d_output], self.d_input, self.d_output, rng)
                }
                _ => crate::Tensor::zeros([self.d_output]),
            };
            store.add(format!("{name}/bias"), b)
        });
        Linear {
            weight,
            bias,
            d_input: self.d_input,
            d_output: self.d_output,
        }
    }
}

/// A dense layer.
#[derive(Clone, Debug)]
pub struct Linear {
    /// Weight `[d_output, d_input]`.
    pub weight: ParamId,
    /// Bias `[d_output]`.
    pub bias: Option<ParamId>,
    /// Input features.
    pub d_input: usize,
    /// Output features.
    pub d_output: usize,
}

impl Linear {
    /// Applies the layer.
    ///
    /// # Shapes
    /// `x: [.., d_input]` → `[.., d_output]`.
    ///
    /// # Panics
    /// If the last axis of `x` is not `d_input`.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        let t = x.tape();
        x.linear(t.param(self.weight), self.bias.map(|b| t.param(b)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Tape, Tensor};
    use rand::SeedableRng;

    #[test]
    fn forward_matches_manual_product() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let lin = LinearConfig::new(2, 3).init(&mut store, "l", &mut rng);
        store.set(
            lin.bias.unwrap(),
            Tensor::from_vec(vec![1.0, 2.0, 3.0], [3]),
        );
        let w = store.get(lin.weight).clone();
        let tape = Tape::new(&store);
        // Exact f32 arithmetic is what this checks (bf16 products round the weights).
        let y = crate::compute::with_compute(crate::Compute::F32, || {
            lin.forward(tape.constant(Tensor::from_vec(vec![1.0, -1.0], [1, 2])))
                .value()
        });
        for o in 0..3 {
            let want = w.data()[o * 2] - w.data()[o * 2 + 1] + (o + 1) as f32;
            assert!((y.data()[o] - want).abs() < 1e-6);
        }
        assert_eq!(store.name(lin.weight), "l/weight");
    }
}
