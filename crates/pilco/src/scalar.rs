//! The scalar type the moment-matching maths is generic over: plain `f64` for evaluation, and a
//! forward-mode dual number [`Dual`] carrying `N` directional derivatives for the policy gradient.
//!
//! Why forward mode: PILCO's analytic gradient (thesis §2.4, App. E) is pages of chain rule through
//! every moment-matching formula, easy to get subtly wrong and hard to keep in step with the
//! forward maths. Writing the forward maths once, generic over [`Scalar`], and evaluating it with
//! dual numbers gives exact derivatives (to rounding) of exactly the code that computes the cost.
//! The price is one pass per `N` parameters; with the small policies PILCO uses (tens to a few
//! hundred parameters) and `N = 8` lanes that is a handful of passes, and `Dual` is `Copy` with no
//! heap allocation, so each pass is a plain loop over fixed-size arrays.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number the PILCO maths can be written over.
///
/// Besides field arithmetic it mixes with `f64` constants (data, kernel hyperparameters) without
/// lifting them first, which keeps the inner loops cheap for [`Dual`].
pub trait Scalar:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivative).
    fn cst(value: f64) -> Self;
    /// The real part (the value the derivatives are taken at).
    fn re(self) -> f64;
    /// e^x.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Zero.
    fn zero() -> Self {
        Self::cst(0.0)
    }
    /// One.
    fn one() -> Self {
        Self::cst(1.0)
    }
}

impl Scalar for f64 {
    fn cst(value: f64) -> Self {
        value
    }
    fn re(self) -> f64 {
        self
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
}

/// A forward-mode dual number: a value and its derivatives along `N` seeded directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub re: f64,
    /// The derivative along each seeded direction.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A variable whose derivative along direction `lane` is one (all others zero); a `lane`
    /// outside `0..N` gives a constant.
    pub fn variable(value: f64, lane: usize) -> Self {
        let mut eps = [0.0; N];
        if let Some(e) = eps.get_mut(lane) {
            *e = 1.0;
        }
        Self { re: value, eps }
    }

    /// Applies a scalar function with value `f` and derivative `df` at `self.re` (chain rule).
    fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= df;
        }
        Self { re: f, eps }
    }
}

impl<const N: usize> Scalar for Dual<N> {
    fn cst(value: f64) -> Self {
        Self {
            re: value,
            eps: [0.0; N],
        }
    }
    fn re(self) -> f64 {
        self.re
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    fn add(mut self, rhs: Self) -> Self {
        self += rhs;
        self
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    fn add_assign(&mut self, rhs: Self) {
        self.re += rhs.re;
        for (a, b) in self.eps.iter_mut().zip(rhs.eps) {
            *a += b;
        }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    fn sub(mut self, rhs: Self) -> Self {
        self -= rhs;
        self
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    fn sub_assign(&mut self, rhs: Self) {
        self.re -= rhs.re;
        for (a, b) in self.eps.iter_mut().zip(rhs.eps) {
            *a -= b;
        }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    fn mul(mut self, rhs: Self) -> Self {
        self *= rhs;
        self
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    fn mul_assign(&mut self, rhs: Self) {
        for (a, b) in self.eps.iter_mut().zip(rhs.eps) {
            *a = *a * rhs.re + self.re * b;
        }
        self.re *= rhs.re;
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    fn div(self, rhs: Self) -> Self {
        let inv = 1.0 / rhs.re;
        let re = self.re / rhs.re;
        let mut eps = self.eps;
        for (a, b) in eps.iter_mut().zip(rhs.eps) {
            *a = (*a - re * b) * inv;
        }
        Self { re, eps }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    fn add(mut self, rhs: f64) -> Self {
        self.re += rhs;
        self
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    fn sub(mut self, rhs: f64) -> Self {
        self.re -= rhs;
        self
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    fn mul(mut self, rhs: f64) -> Self {
        self.re *= rhs;
        for e in &mut self.eps {
            *e *= rhs;
        }
        self
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    fn div(self, rhs: f64) -> Self {
        self * (1.0 / rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dual derivative of a composite expression matches its hand-derived derivative.
    #[test]
    fn dual_derivative_of_composite_matches_hand_derivative() {
        let x = Dual::<2>::variable(0.7, 0);
        let y = Dual::<2>::variable(1.3, 1);
        // f = exp(x*y) / sqrt(y) + sin(x) * ln(y) - cos(y)
        let f = (x * y).exp() / y.sqrt() + x.sin() * y.ln() - y.cos();
        let (xv, yv) = (0.7f64, 1.3f64);
        let dfdx = yv * (xv * yv).exp() / yv.sqrt() + xv.cos() * yv.ln();
        let dfdy = xv * (xv * yv).exp() / yv.sqrt() - 0.5 * (xv * yv).exp() * yv.powf(-1.5)
            + xv.sin() / yv
            + yv.sin();
        assert!((f.eps[0] - dfdx).abs() < 1e-12, "{} vs {}", f.eps[0], dfdx);
        assert!((f.eps[1] - dfdy).abs() < 1e-12, "{} vs {}", f.eps[1], dfdy);
    }
}
