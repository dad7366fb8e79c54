//! Probability distributions over [`crate::Var`]s, differentiable in their parameters.
//!
//! Event dimensions are the last axis: `log_prob` and `entropy` sum over it and return one value
//! per batch row. Sampling takes the noise as an argument (reparameterised `rsample`), so callers
//! own their random streams and results are reproducible.

mod bernoulli;
mod categorical;
mod normal;
mod tanh_normal;
mod two_hot;

pub use bernoulli::Bernoulli;
pub use categorical::Categorical;
pub use normal::Normal;
pub use tanh_normal::TanhNormal;
pub use two_hot::{symexp_bins, two_hot, uniform_bins, TwoHot};

/// `ln √(2π)`.
pub(crate) const HALF_LN_2PI: f32 = 0.918_938_5;
