//! Gaussian squashed by `tanh` (the DreamerV1 actor's action distribution).

use super::Normal;
use crate::{Tensor, Var};

/// `a = tanh(u)`, `u ~ N(mean, std²)` over the last axis.
#[derive(Clone, Copy)]
pub struct TanhNormal<'t> {
    /// The distribution before the squashing.
    pub base: Normal<'t>,
}

impl<'t> TanhNormal<'t> {
    /// A tanh-squashed normal.
    pub fn new(mean: Var<'t>, std: Var<'t>) -> Self {
        TanhNormal {
            base: Normal::new(mean, std),
        }
    }

    /// Reparameterised sample: returns `(a, u)` with `u = μ + σε` and `a = tanh(u)`.
    pub fn rsample(&self, noise: &Tensor) -> (Var<'t>, Var<'t>) {
        let u = self.base.rsample(noise);
        (u.tanh(), u)
    }

    /// `ln p(a)` for `a = tanh(u)` given the pre-squash value `u`, with the change-of-variables
    /// correction `− Σ_d ln(1 − tanh² u)`, computed stably as `2(ln 2 − u − softplus(−2u))`.
    ///
    /// # Shapes
    /// `u: [.., d]` → `[..]`.
    pub fn log_prob_pre_tanh(&self, u: Var<'t>) -> Var<'t> {
        let log_det = ((u + (-2.0 * u).softplus()) * -2.0 + 2.0 * std::f32::consts::LN_2)
            .sum_axis(u.shape().rank() - 1);
        self.base.log_prob(u) - log_det
    }

    /// A deterministic action, `tanh(μ)`.
    pub fn mode(&self) -> Var<'t> {
        self.base.mean.tanh()
    }

    /// Monte-Carlo entropy estimate `−mean_k ln p(a_k)` from `noises` (one tensor per sample), as
    /// DreamerV1's sample-based distribution does.
    ///
    /// # Panics
    /// If `noises` is empty.
    pub fn entropy_estimate(&self, noises: &[Tensor]) -> Var<'t> {
        assert!(
            !noises.is_empty(),
            "TanhNormal::entropy_estimate: no samples"
        );
        let mut acc: Option<Var<'t>> = None;
        for n in noises {
            let (_, u) = self.rsample(n);
            let lp = self.log_prob_pre_tanh(u);
            acc = Some(match acc {
                Some(a) => a + lp,
                None => lp,
            });
        }
        acc.expect("at least one sample") * (-1.0 / noises.len() as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;
    use crate::tape;

    #[test]
    fn log_det_matches_direct_formula() {
        let t = tape();
        let mu = t.constant(Tensor::from_vec(vec![0.3, -0.2], [1, 2]));
        let sd = t.constant(Tensor::from_vec(vec![0.7, 1.1], [1, 2]));
        let d = TanhNormal::new(mu, sd);
        let u = t.constant(Tensor::from_vec(vec![0.4, -1.3], [1, 2]));
        let got = d.log_prob_pre_tanh(u).item();
        let base = d.base.log_prob(u).item();
        let direct: f32 = [0.4f32, -1.3]
            .iter()
            .map(|u| (1.0 - u.tanh().powi(2)).ln())
            .sum();
        assert!((got - (base - direct)).abs() < 1e-5);
    }

    #[test]
    fn grad_of_log_prob() {
        let mu = rand_tensor(&[2, 3], -1.0, 1.0, 1);
        let sd = rand_tensor(&[2, 3], 0.5, 1.5, 2);
        let u = rand_tensor(&[2, 3], -1.5, 1.5, 3);
        assert_grads(&[mu, sd, u], |v| {
            TanhNormal::new(v[0], v[1]).log_prob_pre_tanh(v[2])
        });
    }
}
