//! DreamerV3's symmetric log and its inverse, which squash targets of any scale (rewards,
//! returns, vector observations) into a range a network regresses well.
//!
//! `symlog(x) = sign(x)·ln(1 + |x|)`, derivative `1 / (1 + |x|)`.
//! `symexp(x) = sign(x)·(e^|x| − 1)`, derivative `e^|x|` (= `1 + |y|`).

use super::unary::UnaryFn;
use crate::Var;

/// `sign(x)·ln(1 + |x|)`.
pub fn symlog(x: f32) -> f32 {
    x.signum() * x.abs().ln_1p()
}

/// `sign(x)·(e^|x| − 1)`, the inverse of [`symlog`].
pub fn symexp(x: f32) -> f32 {
    x.signum() * x.abs().exp_m1()
}

/// Elementwise [`symlog`].
pub struct Symlog;

impl UnaryFn for Symlog {
    const NAME: &'static str = "symlog";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        symlog(x)
    }
    #[inline(always)]
    fn df(&self, x: f32, _y: f32) -> f32 {
        1.0 / (1.0 + x.abs())
    }
}

/// Elementwise [`symexp`].
pub struct Symexp;

impl UnaryFn for Symexp {
    const NAME: &'static str = "symexp";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        symexp(x)
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        1.0 + y.abs()
    }
}

impl<'t> Var<'t> {
    /// `sign(x)·ln(1 + |x|)`.
    pub fn symlog(self) -> Var<'t> {
        self.unary(Symlog)
    }

    /// `sign(x)·(e^|x| − 1)`.
    pub fn symexp(self) -> Var<'t> {
        self.unary(Symexp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;

    #[test]
    fn grads_match_finite_differences() {
        for (i, shape) in [vec![7], vec![3, 5]].into_iter().enumerate() {
            // Away from 0, where |x| has its kink (both functions are C¹ there, but the
            // finite difference straddles it).
            let x = rand_away_from_zero(&shape, 0.05, 4.0, i as u64);
            assert_grads(std::slice::from_ref(&x), |v| v[0].symlog());
            assert_grads(&[x], |v| v[0].symexp());
        }
    }

    #[test]
    fn symexp_inverts_symlog_and_both_are_odd() {
        for x in [-1e6f32, -20.0, -1.0, -1e-3, 0.0, 1e-3, 0.5, 3.0, 1e6] {
            let y = symexp(symlog(x));
            assert!((y - x).abs() <= 1e-5 * x.abs().max(1.0), "{x} -> {y}");
            assert_eq!(symlog(-x), -symlog(x));
        }
        assert_eq!(symlog(0.0), 0.0);
        assert!((symlog(1.0) - std::f32::consts::LN_2).abs() < 1e-7);
    }
}
