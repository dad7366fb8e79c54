//! Diagonal Gaussian.

use super::HALF_LN_2PI;
use crate::{Tensor, Var};

/// A diagonal normal distribution `N(mean, std²)` over the last axis.
#[derive(Clone, Copy)]
pub struct Normal<'t> {
    /// Mean `[.., d]`.
    pub mean: Var<'t>,
    /// Standard deviation `[.., d]`, positive.
    pub std: Var<'t>,
}

impl<'t> Normal<'t> {
    /// A distribution from its mean and standard deviation.
    pub fn new(mean: Var<'t>, std: Var<'t>) -> Self {
        Normal { mean, std }
    }

    /// `Σ_d ln N(x; μ, σ)` per row.
    ///
    /// # Shapes
    /// `x: [.., d]` → `[..]`.
    pub fn log_prob(&self, x: Var<'t>) -> Var<'t> {
        let z = (x - self.mean) / self.std;
        let lp = (z.square() * -0.5) - self.std.log() - HALF_LN_2PI;
        lp.sum_axis(lp.shape().rank() - 1)
    }

    /// `Σ_d (½ + ln √(2π) + ln σ)` per row.
    pub fn entropy(&self) -> Var<'t> {
        let h = self.std.log() + (0.5 + HALF_LN_2PI);
        h.sum_axis(h.shape().rank() - 1)
    }

    /// `μ + σ·ε` for standard normal `noise` ε: differentiable in μ and σ.
    pub fn rsample(&self, noise: &Tensor) -> Var<'t> {
        self.mean + self.std * self.mean.tape().constant(noise.clone())
    }

    /// The mode, `μ`.
    pub fn mode(&self) -> Var<'t> {
        self.mean
    }

    /// `KL(self ‖ other)` summed over the last axis:
    /// `Σ_d ln(σ₂/σ₁) + (σ₁² + (μ₁ − μ₂)²)/(2σ₂²) − ½`.
    pub fn kl(&self, other: &Normal<'t>) -> Var<'t> {
        let var_ratio =
            (self.std.square() + (self.mean - other.mean).square()) / (other.std.square() * 2.0);
        let k = other.std.log() - self.std.log() + var_ratio - 0.5;
        k.sum_axis(k.shape().rank() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;
    use crate::tape;

    #[test]
    fn log_prob_entropy_and_kl_closed_forms() {
        let t = tape();
        let mu = t.constant(Tensor::from_vec(vec![0.5, -1.0], [1, 2]));
        let sd = t.constant(Tensor::from_vec(vec![2.0, 0.5], [1, 2]));
        let n = Normal::new(mu, sd);
        let x = t.constant(Tensor::from_vec(vec![1.5, -1.0], [1, 2]));
        let want = -0.5 * 0.25 - 2f32.ln() - HALF_LN_2PI + (-(0.5f32.ln()) - HALF_LN_2PI);
        assert!((n.log_prob(x).item() - want).abs() < 1e-5);
        let h = 2.0 * (0.5 + HALF_LN_2PI) + 2f32.ln() + 0.5f32.ln();
        assert!((n.entropy().item() - h).abs() < 1e-5);
        assert!(n.kl(&n).item().abs() < 1e-6);
        let rs = n
            .rsample(&Tensor::from_vec(vec![1.0, -2.0], [1, 2]))
            .value();
        assert_eq!(rs.data(), &[2.5, -2.0]);
    }

    #[test]
    fn grad_of_log_prob_and_kl() {
        let mu = rand_tensor(&[3, 4], -1.0, 1.0, 1);
        let sd = rand_tensor(&[3, 4], 0.5, 1.5, 2);
        let x = rand_tensor(&[3, 4], -1.0, 1.0, 3);
        assert_grads(&[mu.clone(), sd.clone(), x], |v| {
            Normal::new(v[0], v[1]).log_prob(v[2])
        });
        let (mu2, sd2) = (
            rand_tensor(&[3, 4], -1.0, 1.0, 4),
            rand_tensor(&[3, 4], 0.5, 1.5, 5),
        );
        assert_grads(&[mu, sd, mu2, sd2], |v| {
            Normal::new(v[0], v[1]).kl(&Normal::new(v[2], v[3]))
        });
    }
}
