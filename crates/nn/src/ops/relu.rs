//! Elementwise rectifier max(x, 0).
//!
//! Derivative: d relu/dx = 1 for x > 0, else 0.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise rectifier max(x, 0).
pub struct Relu;

impl UnaryFn for Relu {
    const NAME: &'static str = "relu";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.max(0.0)
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        if x > 0.0 {
            1.0
        } else {
            0.0
        }
    }
}

impl<'t> Var<'t> {
    /// `max(x, 0)`.
    pub fn relu(self) -> Var<'t> {
        self.unary(Relu)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_away_from_zero(&shape, 0.1, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].relu());
        }
    }
}
