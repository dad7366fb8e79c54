//! Test helpers: seeded Gaussian sampling and Monte Carlo moments with standard errors, against
//! which the moment-matching formulas are checked.

use crate::linalg::{cholesky, Mat};
pub(crate) use crate::sampling::standard_normal;
use rand_chacha::ChaCha8Rng;

/// Draws from N(m, S) given S's lower Cholesky factor.
pub(crate) fn sample_gaussian(rng: &mut ChaCha8Rng, m: &[f64], chol: &Mat<f64>) -> Vec<f64> {
    let z: Vec<f64> = (0..m.len()).map(|_| standard_normal(rng)).collect();
    (0..m.len())
        .map(|i| m[i] + (0..=i).map(|k| chol[(i, k)] * z[k]).sum::<f64>())
        .collect()
}

/// Lower Cholesky factor of a test covariance (panics: test-only).
pub(crate) fn chol(s: &Mat<f64>) -> Mat<f64> {
    cholesky(s, "test covariance").expect("test covariance must be SPD")
}

/// Sample moments of a set of vectors with the standard error of every estimate.
pub(crate) struct SampleMoments {
    pub mean: Vec<f64>,
    pub mean_se: Vec<f64>,
    pub cov: Mat<f64>,
    pub cov_se: Mat<f64>,
}

impl SampleMoments {
    pub(crate) fn new(samples: &[Vec<f64>]) -> Self {
        let n = samples.len() as f64;
        let d = samples[0].len();
        let mut mean = vec![0.0; d];
        for s in samples {
            for (m, v) in mean.iter_mut().zip(s) {
                *m += v / n;
            }
        }
        let mut cov: Mat<f64> = Mat::zeros(d, d);
        let mut second: Mat<f64> = Mat::zeros(d, d);
        for s in samples {
            for i in 0..d {
                for j in 0..d {
                    let p = (s[i] - mean[i]) * (s[j] - mean[j]);
                    cov[(i, j)] += p / n;
                    second[(i, j)] += p * p / n;
                }
            }
        }
        let mean_se = (0..d).map(|i| (cov[(i, i)] / n).sqrt()).collect();
        let mut cov_se = Mat::zeros(d, d);
        for i in 0..d {
            for j in 0..d {
                let c: f64 = cov[(i, j)];
                let s: f64 = second[(i, j)];
                cov_se[(i, j)] = ((s - c * c).max(0.0) / n).sqrt();
            }
        }
        Self {
            mean,
            mean_se,
            cov,
            cov_se,
        }
    }
}

/// Asserts |analytic − mc| ≤ 4·se + abs_tol and returns the error in standard errors.
pub(crate) fn assert_within_se(what: &str, analytic: f64, mc: f64, se: f64, abs_tol: f64) -> f64 {
    let err = (analytic - mc).abs();
    assert!(
        err <= 4.0 * se + abs_tol,
        "{what}: moment-matched {analytic:.6} vs Monte Carlo {mc:.6} (se {se:.2e}, |err| {err:.2e})"
    );
    err / se.max(1e-300)
}
