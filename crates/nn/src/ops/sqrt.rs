//! Elementwise square root.
//!
//! Derivative: d √x/dx = 1/(2√x) = 1/(2y).

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise square root.
pub struct Sqrt;

impl UnaryFn for Sqrt {
    const NAME: &'static str = "sqrt";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.sqrt()
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        0.5 / y
    }
}

impl<'t> Var<'t> {
    /// `√x`.
    pub fn sqrt(self) -> Var<'t> {
        self.unary(Sqrt)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, 0.3, 3.0, i as u64);
            assert_grads(&[x], |v| v[0].sqrt());
        }
    }
}
