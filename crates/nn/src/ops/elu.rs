//! Elementwise ELU with α = 1: x for x > 0, eˣ − 1 otherwise.
//!
//! Derivative: d elu/dx = 1 for x > 0, else eˣ = y + 1.

use super::unary::UnaryFn;
use crate::Var;

/// Elementwise ELU with α = 1: x for x > 0, eˣ − 1 otherwise.
pub struct Elu;

impl UnaryFn for Elu {
    const NAME: &'static str = "elu";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        if x > 0.0 {
            x
        } else {
            super::math::exp_m1(x)
        }
    }
    #[inline(always)]
    fn df(&self, x: f32, y: f32) -> f32 {
        if x > 0.0 {
            1.0
        } else {
            y + 1.0
        }
    }
}

impl<'t> Var<'t> {
    /// ELU (α = 1), the activation of the DreamerV1 networks.
    pub fn elu(self) -> Var<'t> {
        self.unary(Elu)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5], vec![2, 3, 4]].into_iter().enumerate() {
            let x = rand_away_from_zero(&shape, 0.1, 2.0, i as u64);
            assert_grads(&[x], |v| v[0].elu());
        }
    }
}
