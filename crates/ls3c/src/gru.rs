//! The GRU cell of DreamerV1 behind [`RecurrentCell`]: `nn`'s [`GruCell`], Keras
//! `GRUCell(units, reset_after=True)` with an input bias and a recurrent bias (two vectors of
//! `3D`):
//!
//! `z = σ(W_z x + b_z + U_z s + c_z)`, `r = σ(W_r x + b_r + U_r s + c_r)`,
//! `n = tanh(W_n x + b_n + r ⊙ (U_n s + c_n))`, `s' = z ⊙ s + (1 − z) ⊙ n`.
//!
//! Parameters: `3D·H + 3D·D + 2·3D`; 241,200 for `D = H = 200`
//! (`docs/reference/algorithms.md` §1.2). The cell, its fused op and its composed reference live
//! in `nn` ([`GruCell`], [`nn::ops::gru_cell`]); this module only puts the cell behind the
//! trait.

pub use nn::layers::{GruCell, GruCellConfig};
use nn::{ParamId, Var};

use crate::RecurrentCell;

impl RecurrentCell for GruCell {
    fn d_input(&self) -> usize {
        self.d_input
    }

    fn d_state(&self) -> usize {
        self.d_hidden
    }

    fn params(&self) -> Vec<ParamId> {
        GruCell::params(self).to_vec()
    }

    #[track_caller]
    fn step<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        self.forward(x, s)
    }

    #[track_caller]
    fn step_composed<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        self.forward_composed(x, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::ParamStore;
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
        assert_eq!((cell.d_input(), cell.d_state()), (7, 5));
    }
}
