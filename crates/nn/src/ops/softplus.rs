//! Elementwise softplus ln(1 + eˣ), computed stably.
//!
//! Derivative: d softplus/dx = σ(x).

use super::unary::UnaryFn;
use crate::Var;

use super::math::{sigmoid, softplus};

/// Elementwise softplus ln(1 + eˣ), computed stably.
pub struct Softplus;

impl UnaryFn for Softplus {
    const NAME: &'static str = "softplus";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        softplus(x)
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        sigmoid(x)
    }
}

impl<'t> Var<'t> {
    /// `ln(1 + eˣ)`.
    pub fn softplus(self) -> Var<'t> {
        self.unary(Softplus)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -4.0, 4.0, i as u64);
            assert_grads(&[x], |v| v[0].softplus());
        }
    }
}
