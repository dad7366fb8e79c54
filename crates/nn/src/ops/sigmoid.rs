//! Elementwise logistic sigmoid σ(x) = 1/(1+e⁻ˣ).
//!
//! Derivative: dσ/dx = σ(1−σ) = y(1−y).

use super::unary::UnaryFn;
use crate::Var;

use super::math::sigmoid;

/// Elementwise logistic sigmoid σ(x) = 1/(1+e⁻ˣ).
pub struct Sigmoid;

impl UnaryFn for Sigmoid {
    const NAME: &'static str = "sigmoid";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        sigmoid(x)
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        y * (1.0 - y)
    }
}

impl<'t> Var<'t> {
    /// `σ(x)`.
    pub fn sigmoid(self) -> Var<'t> {
        self.unary(Sigmoid)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -3.0, 3.0, i as u64);
            assert_grads(&[x], |v| v[0].sigmoid());
        }
    }
}
