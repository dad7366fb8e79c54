//! Elementwise square.
//!
//! Derivative: d x²/dx = 2x.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise square.
pub struct Square;

impl UnaryFn for Square {
    const NAME: &'static str = "square";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x * x
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        2.0 * x
    }
}

impl<'t> Var<'t> {
    /// `x²`.
    pub fn square(self) -> Var<'t> {
        self.unary(Square)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -2.0, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].square());
        }
    }
}
