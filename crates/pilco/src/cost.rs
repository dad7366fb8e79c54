//! PILCO's saturating cost c(x) = 1 − exp(−½ (x − t)ᵀ W (x − t)) (PILCO paper §2.3 eq. 25;
//! thesis §3.4 eqs. 3.43–3.46) and its exact mean and variance under x ~ N(m, S). With μ = m − t:
//! * E\[c\] = 1 − |I + SW|^{-½} exp(−½ μᵀ W(I + SW)⁻¹ μ);
//! * E[exp(−(x−t)ᵀW(x−t))] = |I + 2SW|^{-½} exp(−μᵀ W(I + 2SW)⁻¹ μ), so
//!   Var\[c\] = |I + 2SW|^{-½} exp(−μᵀ W(I + 2SW)⁻¹ μ) − (1 − E\[c\])².
//!
//! Being bounded, the cost lets an uncertain prediction look *worse* than a confident one near
//! the target and *better* far away, which gives PILCO its natural exploration (paper §2.3).

use crate::error::{PilcoError, Result};
use crate::linalg::{dot, Lu, Mat};
use crate::moment_matching::check_gaussian;
use crate::scalar::Scalar;

/// The saturating cost around a target state with a symmetric positive semi-definite weight W
/// (the inverse squared width of the cost in each direction, in 1/state-units²).
#[derive(Clone, Debug, PartialEq)]
pub struct SaturatingCost {
    target: Vec<f64>,
    weight: Mat<f64>,
}

impl SaturatingCost {
    /// A cost with target `target` and weight `weight` (D × D, symmetric, finite).
    pub fn new(target: Vec<f64>, weight: Mat<f64>) -> Result<Self> {
        let d = target.len();
        weight.check_shape("cost weight W", d, d)?;
        if !weight.is_finite() || target.iter().any(|v| !v.is_finite()) {
            return Err(PilcoError::invalid("cost target or weight", "not finite"));
        }
        for i in 0..d {
            for j in 0..i {
                if (weight[(i, j)] - weight[(j, i)]).abs() > 1e-12 * (1.0 + weight[(i, j)].abs()) {
                    return Err(PilcoError::invalid("cost weight W", "must be symmetric"));
                }
            }
        }
        Ok(Self { target, weight })
    }

    /// A cost with diagonal weight 1/width² per state (width in state units; `f64::INFINITY`
    /// ignores that state).
    pub fn with_widths(target: Vec<f64>, widths: &[f64]) -> Result<Self> {
        if widths.len() != target.len() {
            return Err(PilcoError::dim(
                "cost widths (one per state)",
                target.len(),
                widths.len(),
            ));
        }
        if widths.iter().any(|w| w.is_nan() || *w <= 0.0) {
            return Err(PilcoError::invalid("cost widths", "must be positive"));
        }
        let w: Vec<f64> = widths.iter().map(|w| 1.0 / (w * w)).collect();
        Self::new(target, Mat::diag(&w))
    }

    /// State dimension D.
    pub fn state_dim(&self) -> usize {
        self.target.len()
    }

    /// The target state t.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// The cost at a known state.
    pub fn cost(&self, x: &[f64]) -> Result<f64> {
        if x.len() != self.target.len() {
            return Err(PilcoError::dim("cost state", self.target.len(), x.len()));
        }
        let mu: Vec<f64> = x.iter().zip(&self.target).map(|(x, t)| x - t).collect();
        Ok(1.0 - (-0.5 * dot(&mu, &self.weight.mul_vec(&mu))).exp())
    }

    /// E[c(x)] for x ~ N(m, S).
    pub fn expected<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<T> {
        check_gaussian("cost state", m, s, self.target.len())?;
        Ok(T::one() - self.gaussian_exp_moment(m, s, 1.0)?)
    }

    /// (E[c(x)], Var[c(x)]) for x ~ N(m, S).
    pub fn expected_and_variance<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<(T, T)> {
        check_gaussian("cost state", m, s, self.target.len())?;
        let first = self.gaussian_exp_moment(m, s, 1.0)?;
        let second = self.gaussian_exp_moment(m, s, 2.0)?;
        Ok((T::one() - first, second - first * first))
    }

    /// E[exp(−(k/2)(x−t)ᵀW(x−t))] = |I + kSW|^{-½} exp(−(k/2) μᵀW(I + kSW)⁻¹μ).
    fn gaussian_exp_moment<T: Scalar>(&self, m: &[T], s: &Mat<T>, k: f64) -> Result<T> {
        let d = self.target.len();
        let w = self.weight.lift::<T>();
        let mut a = s.mul(&w);
        for i in 0..d {
            for j in 0..d {
                a[(i, j)] = a[(i, j)] * k;
            }
            a[(i, i)] += T::one();
        }
        let lu = Lu::new(&a, "cost matrix I + kSW")?;
        let det = lu.det();
        if det.re().is_nan() || det.re() <= 0.0 {
            return Err(PilcoError::invalid(
                "cost determinant |I + kSW|",
                "not positive",
            ));
        }
        let mu: Vec<T> = m.iter().zip(&self.target).map(|(&x, &t)| x - t).collect();
        let y = lu.solve(&Mat::from_row_major(d, 1, mu.clone())?);
        let wy = w.mul_vec(y.as_slice());
        Ok((dot(&mu, &wy) * (-0.5 * k)).exp() / det.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{assert_within_se, chol, sample_gaussian, SampleMoments};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The expected cost and its variance under a correlated Gaussian state agree with 50k Monte
    /// Carlo samples of c(x), for a non-diagonal weight.
    #[test]
    fn expected_cost_and_variance_agree_with_monte_carlo() {
        let w = Mat::from_rows(&[
            vec![2.0, 0.5, 0.0],
            vec![0.5, 1.0, 0.0],
            vec![0.0, 0.0, 0.5],
        ])
        .unwrap();
        let cost = SaturatingCost::new(vec![1.0, 0.0, -0.5], w).unwrap();
        let m = vec![0.4, 0.3, 0.0];
        let s = Mat::from_rows(&[
            vec![0.3, 0.1, 0.0],
            vec![0.1, 0.5, 0.1],
            vec![0.0, 0.1, 0.8],
        ])
        .unwrap();
        let (mean, var) = cost.expected_and_variance(&m, &s).unwrap();
        assert_eq!(mean, cost.expected(&m, &s).unwrap());
        let l = chol(&s);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let samples: Vec<Vec<f64>> = (0..50_000)
            .map(|_| vec![cost.cost(&sample_gaussian(&mut rng, &m, &l)).unwrap()])
            .collect();
        let mc = SampleMoments::new(&samples);
        let e1 = assert_within_se("expected cost", mean, mc.mean[0], mc.mean_se[0], 1e-12);
        let e2 = assert_within_se(
            "cost variance",
            var,
            mc.cov[(0, 0)],
            mc.cov_se[(0, 0)],
            1e-12,
        );
        eprintln!(
            "cost vs MC: mean {mean:.5} vs {:.5} ({e1:.2} se), var {var:.5} vs {:.5} ({e2:.2} se)",
            mc.mean[0],
            mc.cov[(0, 0)]
        );
    }

    /// With zero state covariance the expected cost is the pointwise cost and the variance zero.
    #[test]
    fn expected_cost_with_zero_covariance_is_pointwise_cost() {
        let cost = SaturatingCost::with_widths(vec![0.0, 1.0], &[0.5, 2.0]).unwrap();
        let m = [0.3, 0.2];
        let (mean, var) = cost.expected_and_variance(&m, &Mat::zeros(2, 2)).unwrap();
        assert!((mean - cost.cost(&m).unwrap()).abs() < 1e-15);
        assert!(var.abs() < 1e-15);
        assert!(cost.cost(&[0.0]).is_err());
        assert!(SaturatingCost::with_widths(vec![0.0], &[0.0]).is_err());
    }
}
