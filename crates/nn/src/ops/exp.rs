//! Elementwise exponential.
//!
//! Derivative: d eˣ/dx = eˣ = y (the output is reused).

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise exponential.
pub struct Exp;

impl UnaryFn for Exp {
    const NAME: &'static str = "exp";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        super::math::exp(x)
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        y
    }
}

impl<'t> Var<'t> {
    /// `eˣ`.
    pub fn exp(self) -> Var<'t> {
        self.unary(Exp)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -2.0, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].exp());
        }
    }
}
