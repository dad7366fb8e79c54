use super::*;
use crate::testutil::{assert_within_se, chol, sample_gaussian, SampleMoments};

fn state_gaussian() -> (Vec<f64>, Mat<f64>) {
    let m = vec![0.2, -0.4, 0.1];
    let s = Mat::from_rows(&[
        vec![0.3, 0.1, 0.0],
        vec![0.1, 0.2, -0.05],
        vec![0.0, -0.05, 0.4],
    ])
    .unwrap();
    (m, s)
}

/// Checks a controller's moment matching against 40k Monte Carlo samples of (x, π(x)); returns the
/// worst error in standard errors.
fn check_against_monte_carlo(c: &impl Controller, seed: u64) -> f64 {
    let (m, s) = state_gaussian();
    let mm = c.moment_match(&m, &s).unwrap();
    let cross = mm.cross_covariance(&s).unwrap();
    let l = chol(&s);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let samples: Vec<Vec<f64>> = (0..40_000)
        .map(|_| {
            let x = sample_gaussian(&mut rng, &m, &l);
            let mut z = x.clone();
            z.extend(c.act(&x).unwrap());
            z
        })
        .collect();
    let mc = SampleMoments::new(&samples);
    let (d, u) = (c.state_dim(), c.action_dim());
    let mut worst: f64 = 0.0;
    for a in 0..u {
        worst = worst.max(assert_within_se(
            "mean",
            mm.mean[a],
            mc.mean[d + a],
            mc.mean_se[d + a],
            1e-12,
        ));
        for b in 0..u {
            let (i, j) = (d + a, d + b);
            worst = worst.max(assert_within_se(
                "cov",
                mm.cov[(a, b)],
                mc.cov[(i, j)],
                mc.cov_se[(i, j)],
                1e-12,
            ));
        }
        for q in 0..d {
            let i = d + a;
            worst = worst.max(assert_within_se(
                "cross",
                cross[(q, a)],
                mc.cov[(q, i)],
                mc.cov_se[(q, i)],
                1e-12,
            ));
        }
    }
    worst
}

/// The linear policy's moments agree with Monte Carlo (they are exact for a linear map).
#[test]
fn linear_controller_agrees_with_monte_carlo() {
    let w = Mat::from_rows(&[vec![1.0, -0.5, 0.3], vec![0.2, 0.4, -1.0]]).unwrap();
    let c = LinearController::new(&w, &[0.1, -0.2]).unwrap();
    let worst = check_against_monte_carlo(&c, 8);
    eprintln!("linear controller vs MC: worst |err|/se {worst:.2}");
}

/// The RBF policy's action mean, covariance and state–action covariance agree with Monte Carlo
/// through the same deterministic policy, with length-scales short enough to be nonlinear.
#[test]
fn rbf_controller_agrees_with_monte_carlo() {
    let mut c = RbfController::random(2, 8, &[0.2, -0.4, 0.1], &[0.6, 0.5, 0.7], 21).unwrap();
    // Scale up the targets so the policy is far from flat, and shorten one length-scale per
    // action so the two actions have different Λ (exercising the cross-output terms).
    let mut p = c.params();
    let (n, d, u) = (8, 3, 2);
    for v in &mut p[n * d..n * d + n * u] {
        *v *= 10.0;
    }
    p[n * d + n * u] = (0.5f64).ln();
    p[n * d + n * u + d + 2] = (0.7f64).ln();
    c.set_params(&p).unwrap();
    let (m, s) = state_gaussian();
    let mm = c.moment_match(&m, &s).unwrap();
    assert!(
        mm.cov[(0, 0)] > 0.01 && mm.cov[(1, 1)] > 0.01,
        "policy too flat: {:?}",
        mm.cov
    );
    let worst = check_against_monte_carlo(&c, 9);
    eprintln!(
        "RBF controller vs MC: action var {:.4},{:.4}, worst |err|/se {worst:.2}",
        mm.cov[(0, 0)],
        mm.cov[(1, 1)]
    );
}

/// Parameter vectors of the wrong length and states of the wrong size are errors.
#[test]
fn controllers_reject_wrong_dimensions() {
    let mut c = RbfController::random(1, 4, &[0.0, 0.0], &[1.0, 1.0], 0).unwrap();
    assert_eq!(c.num_params(), 4 * 2 + 4 + 2);
    assert!(matches!(
        c.set_params(&[0.0; 3]),
        Err(PilcoError::Dimension {
            expected: 14,
            found: 3,
            ..
        })
    ));
    assert!(c.act(&[0.0, 0.0, 0.0]).is_err());
    assert!(LinearController::new(&Mat::zeros(2, 3), &[0.0]).is_err());
    assert!(RbfController::random(1, 4, &[0.0, 0.0], &[1.0], 0).is_err());
}
