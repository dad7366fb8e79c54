//! `scale·x + shift` with scalar constants.
//!
//! Derivative: d(sx + c)/dx = s.

use super::unary::UnaryFn;
use crate::Var;

/// `scale·x + shift` with constants.
pub struct Affine {
    /// Multiplier.
    pub scale: f32,
    /// Offset.
    pub shift: f32,
}

impl UnaryFn for Affine {
    const NAME: &'static str = "affine";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        self.scale * x + self.shift
    }
    #[inline(always)]
    fn df(&self, _x: f32, _y: f32) -> f32 {
        self.scale
    }
}

impl<'t> Var<'t> {
    /// `scale·self + shift`.
    pub fn affine(self, scale: f32, shift: f32) -> Var<'t> {
        self.unary(Affine { scale, shift })
    }

    /// `c·self`.
    pub fn scale(self, c: f32) -> Var<'t> {
        self.affine(c, 0.0)
    }

    /// `self + c`.
    pub fn add_scalar(self, c: f32) -> Var<'t> {
        self.affine(1.0, c)
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_matches_finite_differences() {
        assert_grads(&[rand_tensor(&[3, 7], -1.0, 1.0, 1)], |v| {
            v[0].affine(-2.5, 0.3)
        });
    }
}
