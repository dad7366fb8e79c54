//! Elementwise negation.
//!
//! Derivative: d(−x)/dx = −1.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise negation.
pub struct Neg;

impl UnaryFn for Neg {
    const NAME: &'static str = "neg";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        -x
    }
    #[inline(always)]
    fn df(&self, _x: f32, _y: f32) -> f32 {
        -1.0
    }
}

impl<'t> std::ops::Neg for Var<'t> {
    type Output = Var<'t>;
    fn neg(self) -> Var<'t> {
        self.unary(Neg)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -2.0, 2.0, i as u64);
            assert_grads(&[x], |v| -v[0]);
        }
    }
}
