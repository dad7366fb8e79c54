//! The Light Structured State-Space Cell (LS3C), Section 3.2 of the paper:
//!
//! `z = σ(W_z x + U_z s + b_z)` (eq. 1), `s̃ = tanh(W_s x + U_s s)` (eq. 2),
//! `s' = z ⊙ (A s) + (1 − z) ⊙ s̃` (eq. 3),
//!
//! with `A` a learnable structured transition matrix ([`Transition`]). The paper prints no biases;
//! which ones exist is [`Ls3cBias`].
//!
//! **Parameter count.** The default (diagonal `A`, gate bias only) holds
//! `2·D·H + 2·D·D + D + D` = 160,400 for `D = H = 200`: the number that makes the paper's LS3C
//! RSSM total 487,520 (`docs/reference/algorithms.md` §1.3, where the 400 extras can only be a
//! trainable diagonal plus one bias vector, or two biases with a fixed `A`:
//! [`Transition::Identity`] with [`Ls3cBias::Both`] is that second reading, also 160,400).
//!
//! **Stability.** The diagonal is parametrised as `a_i = tanh(θ_i)`, so `|a_i| < 1` for every
//! value of the raw parameter `θ`. Since `z ∈ (0, 1)` and `|s̃| < 1`, eq. (3) then gives
//! `‖s'‖_∞ ≤ max(‖s‖_∞, 1)`: the state can never grow past 1 once inside, whatever the weights.
//! [`Transition::ShiftDiagonal`] keeps the same bound (each row of `A` is `ρ_i` times a convex
//! combination of shifts, `|ρ_i| < 1`). [`Transition::Full`] is unconstrained and only
//! initialised stable.

use nn::layers::Init;
use nn::{ParamId, ParamStore, Tensor, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::ls3c_op::Ls3cStep;
use crate::roll::roll;
use crate::RecurrentCell;

/// The structure of the transition matrix `A` of eq. (3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transition {
    /// `A = diag(tanh θ)`, `D` parameters; `|a_i| < 1`. The paper's example and the default.
    #[default]
    Diagonal,
    /// A dense learnable `D×D` matrix, `D²` parameters, initialised to the diagonal default's
    /// values but not constrained afterwards.
    Full,
    /// `(A s)_i = ρ_i Σ_{k=−K..K} w_{i,k} s_{(i+k) mod D}`, with `ρ = tanh θ` and
    /// `w_{i,·} = softmax(φ_{i,·})`: a banded circulant matrix that can represent a scaled
    /// translation `ρ·S(Δθ)` of eq. (5) for shifts up to `K = reach`. `D + (2K+1)·D` parameters.
    ShiftDiagonal {
        /// The largest shift `K`.
        reach: usize,
    },
    /// `A = I`, not trainable: LS3C reduced to a GRU without its reset gate.
    Identity,
}

/// Which bias vectors the cell has (eqs. 1–2 print none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ls3cBias {
    /// `b_z` on the update gate only (`D` parameters). The default: the gate bias sets each
    /// unit's memory time scale together with `A`.
    #[default]
    Gate,
    /// `b_s` on the candidate only.
    Candidate,
    /// Both `b_z` and `b_s`.
    Both,
    /// No bias.
    None,
}

/// Configuration of an [`Ls3cCell`].
#[derive(Clone, Copy, Debug)]
pub struct Ls3cConfig {
    /// Input features `H`.
    pub d_input: usize,
    /// State size `D`.
    pub d_state: usize,
    /// Structure of `A`. Default [`Transition::Diagonal`].
    pub transition: Transition,
    /// Bias vectors. Default [`Ls3cBias::Gate`].
    pub bias: Ls3cBias,
    /// Input-kernel initialiser. Default Glorot uniform.
    pub init_input: Init,
    /// Recurrent-kernel initialiser. Default orthogonal.
    pub init_recurrent: Init,
    /// The diagonal of `A` (and `ρ`) starts uniform in this range. Default `(0.5, 0.95)`: a
    /// spread of memory time scales, all stable.
    pub a_range: (f32, f32),
}

impl Ls3cConfig {
    /// The default cell: diagonal `A`, gate bias, 160,400 parameters at `D = H = 200`.
    pub fn new(d_input: usize, d_state: usize) -> Self {
        Ls3cConfig {
            d_input,
            d_state,
            transition: Transition::Diagonal,
            bias: Ls3cBias::Gate,
            init_input: Init::GlorotUniform,
            init_recurrent: Init::Orthogonal { gain: 1.0 },
            a_range: (0.5, 0.95),
        }
    }

    /// Registers `{name}/kernel` `[2D, H]` and `{name}/recurrent_kernel` `[2D, D]` (rows: the z
    /// block, then the s̃ block), `{name}/bias_z`, `{name}/bias_s` `[D]` as configured, and for `A`:
    /// `{name}/a` (`[D]` raw θ, or `[D, D]` for [`Transition::Full`]) and `{name}/shift_logits`
    /// `[D, 2K+1]`.
    ///
    /// # Panics
    /// If a name is already in the store, or `a_range` is not inside `(−1, 1)`.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> Ls3cCell {
        let (h, d) = (self.d_input, self.d_state);
        let (lo, hi) = self.a_range;
        assert!(
            -1.0 < lo && lo <= hi && hi < 1.0,
            "Ls3cConfig: a_range {:?} not in (-1, 1)",
            self.a_range
        );
        let w = self.init_input.tensor(&[2 * d, h], h, 2 * d, rng);
        let u = self.init_recurrent.tensor(&[2 * d, d], d, 2 * d, rng);
        let w = store.add(format!("{name}/kernel"), w);
        let u = store.add(format!("{name}/recurrent_kernel"), u);
        let (has_z, has_s) = match self.bias {
            Ls3cBias::Gate => (true, false),
            Ls3cBias::Candidate => (false, true),
            Ls3cBias::Both => (true, true),
            Ls3cBias::None => (false, false),
        };
        let b_z = has_z.then(|| store.add(format!("{name}/bias_z"), Tensor::zeros([d])));
        let b_s = has_s.then(|| store.add(format!("{name}/bias_s"), Tensor::zeros([d])));
        let a0 = Tensor::uniform([d], lo, hi, rng);
        let theta = a0.map(f32::atanh);
        let (a, shift_logits) = match self.transition {
            Transition::Identity => (None, None),
            Transition::Diagonal => (Some(store.add(format!("{name}/a"), theta)), None),
            Transition::Full => {
                let mut m = vec![0.0; d * d];
                for (i, v) in a0.data().iter().enumerate() {
                    m[i * d + i] = *v;
                }
                (
                    Some(store.add(format!("{name}/a"), Tensor::from_vec(m, [d, d]))),
                    None,
                )
            }
            Transition::ShiftDiagonal { reach } => {
                let n = 2 * reach + 1;
                // Start close to the unshifted diagonal: the centre logit is 2 above the others.
                let mut phi = vec![0.0; d * n];
                for row in phi.chunks_exact_mut(n) {
                    row[reach] = 2.0;
                }
                (
                    Some(store.add(format!("{name}/a"), theta)),
                    Some(store.add(
                        format!("{name}/shift_logits"),
                        Tensor::from_vec(phi, [d, n]),
                    )),
                )
            }
        };
        Ls3cCell {
            w,
            u,
            b_z,
            b_s,
            a,
            shift_logits,
            transition: self.transition,
            d_input: h,
            d_state: d,
        }
    }
}

/// A Light Structured State-Space Cell.
#[derive(Clone, Debug)]
pub struct Ls3cCell {
    /// Input kernel `[2D, H]` (`W_z` rows, then `W_s`).
    pub w: ParamId,
    /// Recurrent kernel `[2D, D]` (`U_z` rows, then `U_s`).
    pub u: ParamId,
    /// Gate bias `[D]`.
    pub b_z: Option<ParamId>,
    /// Candidate bias `[D]`.
    pub b_s: Option<ParamId>,
    /// The raw parameter of `A`: θ `[D]` (diagonal, shift) or the matrix `[D, D]` (full).
    pub a: Option<ParamId>,
    /// The shift logits φ `[D, 2K+1]` of [`Transition::ShiftDiagonal`].
    pub shift_logits: Option<ParamId>,
    /// The structure of `A`.
    pub transition: Transition,
    /// Input features `H`.
    pub d_input: usize,
    /// State size `D`.
    pub d_state: usize,
}

impl Ls3cCell {
    /// `A s` for the cell's structure, row by row.
    ///
    /// # Shapes
    /// `s: [B, D]` → `[B, D]`.
    pub fn transition<'t>(&self, s: Var<'t>) -> Var<'t> {
        let t = s.tape();
        let p = |id: Option<ParamId>| t.param(id.expect("parameter of the configured transition"));
        match self.transition {
            Transition::Identity => s,
            Transition::Diagonal => s * p(self.a).tanh(),
            // (A s) per row is s·Aᵀ.
            Transition::Full => s.linear(p(self.a), None),
            Transition::ShiftDiagonal { reach } => {
                let w = p(self.shift_logits).softmax();
                let d = self.d_state;
                let mut acc: Option<Var<'t>> = None;
                for k in 0..2 * reach + 1 {
                    let wk = w.slice_last(k, 1).reshape([d]);
                    let term = roll(s, k as isize - reach as isize) * wk;
                    acc = Some(match acc {
                        Some(a) => a + term,
                        None => term,
                    });
                }
                acc.expect("at least the centre band") * p(self.a).tanh()
            }
        }
    }

    fn biases<'t>(&self, x: Var<'t>) -> Vec<Var<'t>> {
        let t = x.tape();
        [self.b_z, self.b_s]
            .into_iter()
            .flatten()
            .map(|id| t.param(id))
            .collect()
    }
}

impl RecurrentCell for Ls3cCell {
    fn d_input(&self) -> usize {
        self.d_input
    }

    fn d_state(&self) -> usize {
        self.d_state
    }

    fn params(&self) -> Vec<ParamId> {
        [
            Some(self.w),
            Some(self.u),
            self.b_z,
            self.b_s,
            self.a,
            self.shift_logits,
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    #[track_caller]
    fn step<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let a_s = self.transition(s);
        let (w, u) = (t.param(self.w), t.param(self.u));
        let mut inputs = vec![x, s, a_s, w, u];
        inputs.extend(self.biases(x));
        let mut op = Ls3cStep::new(self.b_z.is_some(), self.b_s.is_some());
        if nn::ops::linear::SMALL_BATCH.contains(&x.shape().rows()) {
            op.weights_t = Some((t.transposed(w), t.transposed(u)));
        }
        t.apply(op, &inputs)
    }

    #[track_caller]
    fn step_composed<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let d = self.d_state;
        let a = x.linear(t.param(self.w), None) + s.linear(t.param(self.u), None);
        let mut a = a.split_last(&[d, d]);
        if let Some(b) = self.b_z {
            a[0] = a[0] + t.param(b);
        }
        if let Some(b) = self.b_s {
            a[1] = a[1] + t.param(b);
        }
        let z = a[0].sigmoid();
        let c = a[1].tanh();
        // z ⊙ (A s) + (1 − z) ⊙ s̃ = s̃ + z ⊙ (A s − s̃)
        c + z * (self.transition(s) - c)
    }
}

#[cfg(test)]
#[path = "ls3c_tests.rs"]
mod tests;
