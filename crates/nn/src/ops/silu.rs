//! Elementwise SiLU (swish), DreamerV3's activation: `x·σ(x)`.
//!
//! Derivative: `σ(x)·(1 + x·(1 − σ(x)))`.

use super::math::sigmoid;
use super::unary::UnaryFn;
use crate::Var;

/// Elementwise `x·σ(x)`.
pub struct Silu;

impl UnaryFn for Silu {
    const NAME: &'static str = "silu";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x * sigmoid(x)
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        let s = sigmoid(x);
        s * (1.0 + x * (1.0 - s))
    }
}

impl<'t> Var<'t> {
    /// `x·σ(x)`.
    pub fn silu(self) -> Var<'t> {
        self.unary(Silu)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_tensor(&shape, -6.0, 6.0, i as u64);
            assert_grads(&[x], |v| v[0].silu());
        }
    }
}
