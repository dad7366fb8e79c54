//! Elementwise clamp to `[lo, hi]`.
//!
//! Derivative: 1 strictly inside the interval, 0 where the value was clamped.

use super::unary::UnaryFn;
use crate::Var;

/// Clamp to `[lo, hi]`.
pub struct Clamp {
    /// Lower bound.
    pub lo: f32,
    /// Upper bound.
    pub hi: f32,
}

impl UnaryFn for Clamp {
    const NAME: &'static str = "clamp";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.clamp(self.lo, self.hi)
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        if x > self.lo && x < self.hi {
            1.0
        } else {
            0.0
        }
    }
}

impl<'t> Var<'t> {
    /// Clamps to `[lo, hi]`; no gradient flows where the value was clamped.
    ///
    /// # Panics
    /// If `lo > hi` (from [`f32::clamp`], on the first element).
    pub fn clamp(self, lo: f32, hi: f32) -> Var<'t> {
        self.unary(Clamp { lo, hi })
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        // Values in [0.1, 2) with random sign; bounds at ±1.05 stay > ε away from every value
        // because values are drawn away from them below.
        let x = rand_away_from_zero(&[5, 3], 0.1, 2.0, 3).map(|v| {
            if (v.abs() - 1.05).abs() < 0.05 {
                v * 0.5
            } else {
                v
            }
        });
        assert_grads(&[x], |v| v[0].clamp(-1.05, 1.05));
    }
}
