//! Elementwise natural logarithm.
//!
//! Derivative: d ln x/dx = 1/x.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise natural logarithm.
pub struct Log;

impl UnaryFn for Log {
    const NAME: &'static str = "log";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.ln()
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        1.0 / x
    }
}

impl<'t> Var<'t> {
    /// `ln x`; NaN for negative inputs.
    pub fn log(self) -> Var<'t> {
        self.unary(Log)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, 0.3, 3.0, i as u64);
            assert_grads(&[x], |v| v[0].log());
        }
    }
}
