//! Recurrent cells for the RSSM's deterministic path, behind one trait, [`RecurrentCell`]:
//!
//! - [`GruCell`]: the Keras `GRUCell(reset_after=True)` of DreamerV1 (two bias vectors);
//! - [`Ls3cCell`]: the paper's Light Structured State-Space Cell, eqs. (1)–(3) of Section 3.2,
//!   with a learnable structured transition `A` ([`Transition`]).
//!
//! Each cell has a fused step (one [`nn::Op`] per time step holding both matrix products and
//! all gate arithmetic, with a hand-written backward: `nn`'s [`nn::ops::gru_cell`] for the GRU,
//! [`ls3c_op::Ls3cStep`] for LS3C)
//! and a composed step built from `nn`'s elementary ops, used as the reference in gradient tests.
//!
//! ```
//! use ls3c::{Ls3cConfig, RecurrentCell};
//! use nn::{ParamStore, Tape, Tensor};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut store = ParamStore::new();
//! let cell = Ls3cConfig::new(200, 200).init(&mut store, "cell", &mut rng);
//! // Four 200x200 matrices, the diagonal of A and the gate bias: 160,400
//! // (docs/reference/algorithms.md §1.3).
//! assert_eq!(cell.n_params(&store), 160_400);
//! let tape = Tape::new(&store);
//! let x = tape.constant(Tensor::zeros([4, 200]));
//! let s = tape.constant(Tensor::zeros([4, 200]));
//! assert_eq!(cell.step(x, s).dims(), vec![4, 200]);
//! ```

mod any;
mod gru;
mod ls3c;
pub mod ls3c_op;
mod mm;
pub mod roll;

pub use any::{AnyCell, CellKind, UnknownCell};
pub use gru::{GruCell, GruCellConfig};
pub use ls3c::{Ls3cBias, Ls3cCell, Ls3cConfig, Transition};

use nn::{ParamId, ParamStore, Var};

/// A recurrent cell `s' = f(x, s)` whose state is a single vector per row.
pub trait RecurrentCell {
    /// Input features `H`.
    fn d_input(&self) -> usize;

    /// State size `D`.
    fn d_state(&self) -> usize;

    /// The cell's parameters, in registration order.
    fn params(&self) -> Vec<ParamId>;

    /// One step with the fused op (the fast path).
    ///
    /// # Shapes
    /// `x: [B, H]`, `s: [B, D]` → `[B, D]`.
    fn step<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t>;

    /// The same step composed from `nn`'s elementary ops: slower, used as the reference.
    ///
    /// # Shapes
    /// As [`RecurrentCell::step`].
    fn step_composed<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t>;

    /// Number of scalar parameters.
    fn n_params(&self, store: &ParamStore) -> usize {
        self.params().iter().map(|&id| store.get(id).numel()).sum()
    }
}
