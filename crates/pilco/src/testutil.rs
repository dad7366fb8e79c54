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

/// Checks a dynamics model's moment matching at N(m, S) against `samples` Monte Carlo draws
/// (x ~ N(m, S), then f ~ the model's predictive distribution at x) within 4 standard errors;
/// returns the worst error in standard errors.
pub(crate) fn check_model_against_monte_carlo(
    model: &impl crate::moment_matching::DynamicsModel,
    m: &[f64],
    s: &Mat<f64>,
    samples: usize,
    seed: u64,
) -> f64 {
    use rand::SeedableRng;
    let mm = model.moment_match(m, s).unwrap();
    let cross = mm.cross_covariance(s).unwrap();
    let l = chol(s);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let draws: Vec<Vec<f64>> = (0..samples)
        .map(|_| {
            let x = sample_gaussian(&mut rng, m, &l);
            let (mu, var) = model.predict(&x).unwrap();
            let mut z = x;
            for (mu, v) in mu.iter().zip(var) {
                z.push(mu + v.sqrt() * standard_normal(&mut rng));
            }
            z
        })
        .collect();
    let mc = SampleMoments::new(&draws);
    let (d, e) = (m.len(), mm.mean.len());
    let mut worst: f64 = 0.0;
    for a in 0..e {
        let i = d + a;
        worst = worst.max(assert_within_se(
            "mean",
            mm.mean[a],
            mc.mean[i],
            mc.mean_se[i],
            1e-9,
        ));
        for b in 0..e {
            let j = d + b;
            worst = worst.max(assert_within_se(
                "cov",
                mm.cov[(a, b)],
                mc.cov[(i, j)],
                mc.cov_se[(i, j)],
                1e-9,
            ));
        }
        for q in 0..d {
            worst = worst.max(assert_within_se(
                "cross",
                cross[(q, a)],
                mc.cov[(q, i)],
                mc.cov_se[(q, i)],
                1e-9,
            ));
        }
    }
    worst
}
