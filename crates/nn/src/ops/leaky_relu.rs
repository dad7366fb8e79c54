//! Elementwise leaky rectifier: x for x > 0, slope·x otherwise.
//!
//! Derivative: 1 for x > 0, slope otherwise.

use super::unary::UnaryFn;
use crate::Var;

/// Leaky ReLU with a given negative slope.
pub struct LeakyRelu {
    /// Slope for negative inputs.
    pub slope: f32,
}

impl UnaryFn for LeakyRelu {
    const NAME: &'static str = "leaky_relu";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        if x > 0.0 {
            x
        } else {
            self.slope * x
        }
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        if x > 0.0 {
            1.0
        } else {
            self.slope
        }
    }
}

impl<'t> Var<'t> {
    /// Leaky ReLU: `x` for `x > 0`, `slope·x` otherwise.
    pub fn leaky_relu(self, slope: f32) -> Var<'t> {
        self.unary(LeakyRelu { slope })
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        for (i, shape) in [vec![9], vec![4, 3]].into_iter().enumerate() {
            assert_grads(&[rand_away_from_zero(&shape, 0.1, 2.0, i as u64)], |v| {
                v[0].leaky_relu(0.2)
            });
        }
    }
}
