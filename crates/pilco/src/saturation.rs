//! Sine squashing of the policy output, u ↦ u_max · sin(u) (PILCO paper §2.2, thesis §3.5.3 and
//! App. A.1), so actions respect |u| ≤ u_max, moment matched exactly for u ~ N(m, S):
//! * E[sin uᵢ] = exp(−Sᵢᵢ/2) sin mᵢ;
//! * E[sin uᵢ sin uⱼ] = ½ (e^{−(Sᵢᵢ+Sⱼⱼ−2Sᵢⱼ)/2} cos(mᵢ−mⱼ) − e^{−(Sᵢᵢ+Sⱼⱼ+2Sᵢⱼ)/2} cos(mᵢ+mⱼ));
//! * Cov[u, sin uᵢ] = S ∂E[sin uᵢ]/∂m (Stein's lemma), so C = S⁻¹Cov[u, y] is diagonal with
//!   Cᵢᵢ = u_max,ᵢ exp(−Sᵢᵢ/2) cos mᵢ.

use crate::error::{PilcoError, Result};
use crate::linalg::Mat;
use crate::moment_matching::{check_gaussian, GaussianMap};
use crate::scalar::Scalar;

/// The squashing u ↦ u_max · sin(u), elementwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SineSaturation {
    u_max: Vec<f64>,
}

impl SineSaturation {
    /// A saturation with bound `u_max[i] > 0` for action i.
    pub fn new(u_max: Vec<f64>) -> Result<Self> {
        if u_max.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(PilcoError::invalid(
                "saturation u_max",
                "must be positive and finite",
            ));
        }
        Ok(Self { u_max })
    }

    /// The bounds u_max.
    pub fn u_max(&self) -> &[f64] {
        &self.u_max
    }

    /// u_max · sin(u) for a known `u`.
    pub fn apply(&self, u: &[f64]) -> Result<Vec<f64>> {
        if u.len() != self.u_max.len() {
            return Err(PilcoError::dim(
                "saturation input",
                self.u_max.len(),
                u.len(),
            ));
        }
        Ok(u.iter()
            .zip(&self.u_max)
            .map(|(u, b)| b * u.sin())
            .collect())
    }

    /// Moment matches u ~ N(m, S) through the saturation (equations in the module doc).
    pub fn moment_match<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<GaussianMap<T>> {
        let k = self.u_max.len();
        check_gaussian("saturation input", m, s, k)?;
        let decay: Vec<T> = (0..k).map(|i| (s[(i, i)] * -0.5).exp()).collect();
        let mean: Vec<T> = (0..k)
            .map(|i| decay[i] * m[i].sin() * self.u_max[i])
            .collect();
        let mut cov = Mat::zeros(k, k);
        let mut io = Mat::zeros(k, k);
        for i in 0..k {
            io[(i, i)] = decay[i] * m[i].cos() * self.u_max[i];
            for j in 0..=i {
                let sum_var = s[(i, i)] + s[(j, j)];
                let minus = ((sum_var - s[(i, j)] * 2.0) * -0.5).exp() * (m[i] - m[j]).cos();
                let plus = ((sum_var + s[(i, j)] * 2.0) * -0.5).exp() * (m[i] + m[j]).cos();
                let second = (minus - plus) * 0.5 * (self.u_max[i] * self.u_max[j]);
                let v = second - mean[i] * mean[j];
                cov[(i, j)] = v;
                cov[(j, i)] = v;
            }
        }
        Ok(GaussianMap { mean, cov, io })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{assert_within_se, chol, sample_gaussian, SampleMoments};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Mean, covariance and input–output covariance of 2·sin(u₀), 0.5·sin(u₁) for correlated
    /// Gaussian u with variances large enough to saturate agree with 50k Monte Carlo samples.
    #[test]
    fn sine_saturation_agrees_with_monte_carlo() {
        let sat = SineSaturation::new(vec![2.0, 0.5]).unwrap();
        let m = vec![0.7, -1.1];
        let s = Mat::from_rows(&[vec![0.8, -0.3], vec![-0.3, 0.5]]).unwrap();
        let mm = sat.moment_match(&m, &s).unwrap();
        let cross = mm.cross_covariance(&s).unwrap();
        let l = chol(&s);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let samples: Vec<Vec<f64>> = (0..50_000)
            .map(|_| {
                let u = sample_gaussian(&mut rng, &m, &l);
                let mut z = u.clone();
                z.extend(sat.apply(&u).unwrap());
                z
            })
            .collect();
        let mc = SampleMoments::new(&samples);
        let mut worst: f64 = 0.0;
        for a in 0..2 {
            worst = worst.max(assert_within_se(
                "mean",
                mm.mean[a],
                mc.mean[2 + a],
                mc.mean_se[2 + a],
                1e-12,
            ));
            for b in 0..2 {
                let (i, j) = (2 + a, 2 + b);
                worst = worst.max(assert_within_se(
                    "cov",
                    mm.cov[(a, b)],
                    mc.cov[(i, j)],
                    mc.cov_se[(i, j)],
                    1e-12,
                ));
                worst = worst.max(assert_within_se(
                    "cross",
                    cross[(b, a)],
                    mc.cov[(b, i)],
                    mc.cov_se[(b, i)],
                    1e-12,
                ));
            }
        }
        eprintln!(
            "sine saturation vs MC: mean {:?} vs {:?}, worst |err|/se {worst:.2}",
            mm.mean,
            &mc.mean[2..]
        );
        // Saturation bounds the mean whatever the input.
        assert!(mm.mean[0].abs() <= 2.0 && mm.mean[1].abs() <= 0.5);
    }

    /// Non-positive bounds and wrong sizes are errors.
    #[test]
    fn saturation_rejects_bad_bounds_and_sizes() {
        assert!(SineSaturation::new(vec![1.0, 0.0]).is_err());
        let sat = SineSaturation::new(vec![1.0]).unwrap();
        assert!(sat.apply(&[0.0, 1.0]).is_err());
        assert!(sat.moment_match(&[0.0], &Mat::<f64>::identity(2)).is_err());
    }
}
