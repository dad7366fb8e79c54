//! Elementwise absolute value.
//!
//! Derivative: d|x|/dx = sign(x), taken as 0 at x = 0.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise absolute value.
pub struct Abs;

impl UnaryFn for Abs {
    const NAME: &'static str = "abs";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.abs()
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
}

impl<'t> Var<'t> {
    /// `|x|`.
    pub fn abs(self) -> Var<'t> {
        self.unary(Abs)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_away_from_zero(&shape, 0.1, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].abs());
        }
    }
}
