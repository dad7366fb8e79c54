//! GRU cell with PyTorch's `nn.GRUCell` equations (gate order r, z, n; reset applied after the
//! recurrent matrix product, the same as Keras `GRUCell(reset_after=True)` used by DreamerV1 up to
//! the gate order of the stacked weights):
//!
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.

use rand::Rng;

use super::Init;
use crate::{ParamId, ParamStore, Tensor, Var};

/// Configuration of a [`GruCell`].
#[derive(Clone, Copy, Debug)]
pub struct GruCellConfig {
    /// Input features.
    pub d_input: usize,
    /// State size.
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

    /// Registers `{name}/weight_ih` `[3H, in]`, `{name}/weight_hh` `[3H, H]`, `{name}/bias_ih` and
    /// `{name}/bias_hh` `[3H]` (PyTorch's names and layouts).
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
            w_ih: store.add(format!("{name}/weight_ih"), w_ih),
            w_hh: store.add(format!("{name}/weight_hh"), w_hh),
            b_ih: store.add(format!("{name}/bias_ih"), Tensor::zeros([3 * h])),
            b_hh: store.add(format!("{name}/bias_hh"), Tensor::zeros([3 * h])),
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
    /// State size `H`.
    pub d_hidden: usize,
}

impl GruCell {
    /// One step, as the fused op [`crate::ops::gru_cell::gru_cell`].
    ///
    /// # Shapes
    /// `x: [B, in]`, `h: [B, H]` → `[B, H]`.
    ///
    /// # Panics
    /// If the shapes do not match the cell.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>, h: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let p = |id| t.param(id);
        crate::ops::gru_cell::gru_cell(x, h, p(self.w_ih), p(self.w_hh), p(self.b_ih), p(self.b_hh))
    }
}
