//! The GRU cell, the workspace's one implementation (the RSSM's DreamerV1 cell, behind `ls3c`'s
//! `RecurrentCell`, is this type): PyTorch's `nn.GRUCell` equations, gate order r, z, n, with the
//! reset gate applied after the recurrent matrix product, which is Keras'
//! `GRUCell(reset_after=True)` of DreamerV1 up to the order of the stacked gate rows:
//!
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
//!
//! Parameters: `3H·in + 3H·H + 2·3H`; 241,200 for `in = H = 200`. The parameter names are Keras'
//! (`kernel`, `recurrent_kernel`, `bias`, `recurrent_bias`: the names in saved RSSM weights),
//! holding PyTorch's `weight_ih`, `weight_hh`, `bias_ih`, `bias_hh` as they are; importing
//! TensorFlow weights means swapping the first two row blocks (Keras stores z, r, h).

use rand::Rng;

use super::Init;
use crate::ops::gru_cell::{gru_cell, gru_cell_composed};
use crate::{ParamId, ParamStore, Tensor, Var};

/// Configuration of a [`GruCell`].
#[derive(Clone, Copy, Debug)]
pub struct GruCellConfig {
    /// Input features.
    pub d_input: usize,
    /// State size `H`.
    pub d_hidden: usize,
    /// Input-kernel initialiser. Default Glorot uniform (Keras).
    pub init_input: Init,
    /// Recurrent-kernel initialiser. Default orthogonal (Keras).
    pub init_recurrent: Init,
}

impl GruCellConfig {
    /// A cell with Keras' default initialisers and zero biases.
    pub fn new(d_input: usize, d_hidden: usize) -> Self {
        GruCellConfig {
            d_input,
            d_hidden,
            init_input: Init::GlorotUniform,
            init_recurrent: Init::Orthogonal { gain: 1.0 },
        }
    }

    /// Registers `{name}/kernel` `[3H, in]`, `{name}/recurrent_kernel` `[3H, H]`, `{name}/bias`
    /// and `{name}/recurrent_bias` `[3H]`, in that order; the rows of each are the r, z, n
    /// blocks.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> GruCell {
        let (i, h) = (self.d_input, self.d_hidden);
        let w_ih = self.init_input.tensor(&[3 * h, i], i, 3 * h, rng);
        // Keras initialises the recurrent kernel as one orthogonal [H, 3H] matrix.
        let w_hh = self.init_recurrent.tensor(&[3 * h, h], h, 3 * h, rng);
        GruCell {
            w_ih: store.add(format!("{name}/kernel"), w_ih),
            w_hh: store.add(format!("{name}/recurrent_kernel"), w_hh),
            b_ih: store.add(format!("{name}/bias"), Tensor::zeros([3 * h])),
            b_hh: store.add(format!("{name}/recurrent_bias"), Tensor::zeros([3 * h])),
            d_input: i,
            d_hidden: h,
        }
    }
}

/// A GRU cell.
#[derive(Clone, Debug)]
pub struct GruCell {
    /// Input weights `[3H, in]`, rows r, z, n.
    pub w_ih: ParamId,
    /// Recurrent weights `[3H, H]`.
    pub w_hh: ParamId,
    /// Input bias `[3H]`.
    pub b_ih: ParamId,
    /// Recurrent bias `[3H]`.
    pub b_hh: ParamId,
    /// Input features.
    pub d_input: usize,
    /// State size `H`.
    pub d_hidden: usize,
}

impl GruCell {
    /// The parameters in registration order: `w_ih`, `w_hh`, `b_ih`, `b_hh`.
    pub fn params(&self) -> [ParamId; 4] {
        [self.w_ih, self.w_hh, self.b_ih, self.b_hh]
    }

    /// One step, as the fused op [`crate::ops::gru_cell::gru_cell`].
    ///
    /// # Shapes
    /// `x: [B, in]`, `h: [B, H]` → `[B, H]`.
    ///
    /// # Panics
    /// If the shapes do not match the cell.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>, h: Var<'t>) -> Var<'t> {
        let [w_ih, w_hh, b_ih, b_hh] = self.params().map(|id| x.tape().param(id));
        gru_cell(x, h, w_ih, w_hh, b_ih, b_hh)
    }

    /// The same step composed from elementary ops
    /// ([`crate::ops::gru_cell::gru_cell_composed`]): slower, the reference in tests.
    ///
    /// # Shapes
    /// As [`GruCell::forward`].
    ///
    /// # Panics
    /// As [`GruCell::forward`].
    #[track_caller]
    pub fn forward_composed<'t>(&self, x: Var<'t>, h: Var<'t>) -> Var<'t> {
        let [w_ih, w_hh, b_ih, b_hh] = self.params().map(|id| x.tape().param(id));
        gru_cell_composed(x, h, w_ih, w_hh, b_ih, b_hh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn registers_keras_names_and_shapes_in_order() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let cell = GruCellConfig::new(7, 5).init(&mut store, "rssm/cell", &mut rng);
        let expected = [
            ("rssm/cell/kernel", vec![15, 7]),
            ("rssm/cell/recurrent_kernel", vec![15, 5]),
            ("rssm/cell/bias", vec![15]),
            ("rssm/cell/recurrent_bias", vec![15]),
        ];
        assert_eq!(store.ids(), cell.params().to_vec());
        for ((name, dims), id) in expected.iter().zip(cell.params()) {
            assert_eq!(store.id(name), Some(id), "{name}");
            assert_eq!(store.get(id).dims(), dims.as_slice(), "{name}");
        }
        let n: usize = cell.params().iter().map(|&id| store.get(id).numel()).sum();
        assert_eq!(n, 15 * 7 + 15 * 5 + 2 * 15);
    }

    #[test]
    fn fused_step_matches_the_composed_step_in_values_and_gradients() {
        let (b, i, h) = (5, 6, 7);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut store = ParamStore::new();
        let cell = GruCellConfig::new(i, h).init(&mut store, "gru", &mut rng);
        // Non-zero biases so that their gradients are exercised.
        store.set(
            cell.b_ih,
            crate::gradcheck::rand_tensor(&[3 * h], -0.5, 0.5, 13),
        );
        store.set(
            cell.b_hh,
            crate::gradcheck::rand_tensor(&[3 * h], -0.5, 0.5, 14),
        );
        let x0 = crate::gradcheck::rand_tensor(&[b, i], -1.0, 1.0, 11);
        let h0 = crate::gradcheck::rand_tensor(&[b, h], -1.0, 1.0, 12);
        let run = |fused: bool| {
            let tape = crate::Tape::new(&store);
            let (x, s) = (tape.leaf(x0.clone()), tape.leaf(h0.clone()));
            let step = |x, s| {
                if fused {
                    cell.forward(x, s)
                } else {
                    cell.forward_composed(x, s)
                }
            };
            // Two steps, so the gradient also flows through the state.
            let s1 = step(x, s);
            let s2 = step(x, s1);
            let y = s2.value();
            let g = tape.backward((s2 * s2).sum() + s1.sum()).unwrap();
            let mut grads = vec![g.wrt(x).unwrap().clone(), g.wrt(s).unwrap().clone()];
            grads.extend(cell.params().iter().map(|&id| g.param(id).unwrap().clone()));
            (y, grads)
        };
        let ((yf, gf), (yc, gc)) = (run(true), run(false));
        // bf16 products round each operand to 2⁻⁸ relative.
        let tol = match crate::compute::active() {
            crate::Compute::Bf16 => 2e-2,
            crate::Compute::F32 => 1e-5,
        };
        assert!(yf.max_abs_diff(&yc) < tol, "{}", yf.max_abs_diff(&yc));
        for (k, (a, b)) in gf.iter().zip(&gc).enumerate() {
            assert!(
                a.max_abs_diff(b) < 10.0 * tol,
                "grad {k}: {}",
                a.max_abs_diff(b)
            );
        }
    }
}
