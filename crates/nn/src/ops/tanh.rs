//! Elementwise hyperbolic tangent.
//!
//! Derivative: d tanh x/dx = 1 − tanh²x = 1 − y².

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise hyperbolic tangent.
pub struct Tanh;

impl UnaryFn for Tanh {
    const NAME: &'static str = "tanh";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        super::math::tanh(x)
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        1.0 - y * y
    }
}

impl<'t> Var<'t> {
    /// `tanh x`.
    pub fn tanh(self) -> Var<'t> {
        self.unary(Tanh)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -2.0, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].tanh());
        }
    }
}
