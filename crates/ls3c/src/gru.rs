//! The GRU cell of DreamerV1: Keras `GRUCell(units, reset_after=True)`, with an input bias and a
//! recurrent bias (two vectors of `3D`):
//!
//! `z = σ(W_z x + b_z + U_z s + c_z)`, `r = σ(W_r x + b_r + U_r s + c_r)`,
//! `n = tanh(W_n x + b_n + r ⊙ (U_n s + c_n))`, `s' = z ⊙ s + (1 − z) ⊙ n`.
//!
//! Parameters: `3D·H + 3D·D + 2·3D`; 241,200 for `D = H = 200` (algorithms.md §1.2).
//!
//! This is exactly the arithmetic of `torch.nn.GRUCell`, so the fused step is `nn`'s
//! [`nn::ops::gru_cell`] op and the weight rows are in its gate order, r, z, n. (Keras stores the
//! same computation with its rows in the order z, r, h: importing TensorFlow weights means
//! swapping the first two row blocks.)

use nn::layers::Init;
use nn::{ParamId, ParamStore, Tensor, Var};
use rand::Rng;

use crate::RecurrentCell;
use nn::ops::gru_cell::gru_cell;

/// Configuration of a [`GruCell`].
#[derive(Clone, Copy, Debug)]
pub struct GruCellConfig {
    /// Input features `H`.
    pub d_input: usize,
    /// State size `D`.
    pub d_state: usize,
    /// Input-kernel initialiser. Default Glorot uniform (Keras).
    pub init_input: Init,
    /// Recurrent-kernel initialiser. Default orthogonal (Keras).
    pub init_recurrent: Init,
}

impl GruCellConfig {
    /// A cell with Keras' default initialisers and zero biases.
    pub fn new(d_input: usize, d_state: usize) -> Self {
        GruCellConfig {
            d_input,
            d_state,
            init_input: Init::GlorotUniform,
            init_recurrent: Init::Orthogonal { gain: 1.0 },
        }
    }

    /// Registers `{name}/kernel` `[3D, H]`, `{name}/recurrent_kernel` `[3D, D]`, `{name}/bias`
    /// and `{name}/recurrent_bias` `[3D]`; rows of each are the r, z, n blocks in that order.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> GruCell {
        let (h, d) = (self.d_input, self.d_state);
        let w = self.init_input.tensor(&[3 * d, h], h, 3 * d, rng);
        let u = self.init_recurrent.tensor(&[3 * d, d], d, 3 * d, rng);
        GruCell {
            w: store.add(format!("{name}/kernel"), w),
            u: store.add(format!("{name}/recurrent_kernel"), u),
            b: store.add(format!("{name}/bias"), Tensor::zeros([3 * d])),
            c: store.add(format!("{name}/recurrent_bias"), Tensor::zeros([3 * d])),
            d_input: h,
            d_state: d,
        }
    }
}

/// A Keras-style GRU cell (reset after the recurrent product).
#[derive(Clone, Debug)]
pub struct GruCell {
    /// Input kernel `[3D, H]`.
    pub w: ParamId,
    /// Recurrent kernel `[3D, D]`.
    pub u: ParamId,
    /// Input bias `[3D]`.
    pub b: ParamId,
    /// Recurrent bias `[3D]`.
    pub c: ParamId,
    /// Input features `H`.
    pub d_input: usize,
    /// State size `D`.
    pub d_state: usize,
}

impl RecurrentCell for GruCell {
    fn d_input(&self) -> usize {
        self.d_input
    }

    fn d_state(&self) -> usize {
        self.d_state
    }

    fn params(&self) -> Vec<ParamId> {
        vec![self.w, self.u, self.b, self.c]
    }

    #[track_caller]
    fn step<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let p = [self.w, self.u, self.b, self.c].map(|id| t.param(id));
        gru_cell(x, s, p[0], p[1], p[2], p[3])
    }

    #[track_caller]
    fn step_composed<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let d = self.d_state;
        let gi = x
            .linear(t.param(self.w), Some(t.param(self.b)))
            .split_last(&[d, d, d]);
        let gh = s
            .linear(t.param(self.u), Some(t.param(self.c)))
            .split_last(&[d, d, d]);
        let r = (gi[0] + gh[0]).sigmoid();
        let z = (gi[1] + gh[1]).sigmoid();
        let n = (gi[2] + r * gh[2]).tanh();
        // z ⊙ s + (1 − z) ⊙ n = n + z ⊙ (s − n)
        n + z * (s - n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn parameter_count_is_keras_reset_after() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let cell = GruCellConfig::new(200, 200).init(&mut store, "gru", &mut rng);
        // 600·200 + 600·200 + 2·600
        assert_eq!(cell.n_params(&store), 241_200);
        let cell = GruCellConfig::new(7, 5).init(&mut store, "small", &mut rng);
        assert_eq!(cell.n_params(&store), 15 * 7 + 15 * 5 + 30);
    }

    #[test]
    fn fused_step_matches_the_composed_cell_in_values_and_gradients() {
        let (b, h, d) = (5, 6, 7);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut store = ParamStore::new();
        let cell = GruCellConfig::new(h, d).init(&mut store, "gru", &mut rng);
        // Non-zero biases so that their gradients are exercised.
        store.set(cell.b, nn::gradcheck::rand_tensor(&[3 * d], -0.5, 0.5, 13));
        store.set(cell.c, nn::gradcheck::rand_tensor(&[3 * d], -0.5, 0.5, 14));
        let x0 = nn::gradcheck::rand_tensor(&[b, h], -1.0, 1.0, 11);
        let s0 = nn::gradcheck::rand_tensor(&[b, d], -1.0, 1.0, 12);
        let run = |fused: bool| {
            let tape = nn::Tape::new(&store);
            let (x, s) = (tape.leaf(x0.clone()), tape.leaf(s0.clone()));
            let step = |x, s| {
                if fused {
                    cell.step(x, s)
                } else {
                    cell.step_composed(x, s)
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
        assert!(yf.max_abs_diff(&yc) < 1e-5);
        for (i, (a, b)) in gf.iter().zip(&gc).enumerate() {
            assert!(a.max_abs_diff(b) < 1e-4, "grad {i}: {}", a.max_abs_diff(b));
        }
    }
}
