use crate::gp::{Gp, GpHyperparameters};
use crate::linalg::Mat;
use crate::testutil::{assert_within_se, chol, sample_gaussian, standard_normal, SampleMoments};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 2-output GP on 3-D inputs with hand-set hyperparameters (different length-scales per output,
/// so the cross-output terms with Λa ≠ Λb are exercised).
fn test_gp() -> Gp {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 30;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for _ in 0..n {
        let p: Vec<f64> = (0..3).map(|_| 3.0 * rng.random::<f64>() - 1.5).collect();
        y.push(p[0].sin() + 0.5 * p[1] * p[2] + 0.05 * standard_normal(&mut rng));
        y.push((p[1] - p[0]).cos() + 0.05 * standard_normal(&mut rng));
        x.extend(p);
    }
    let hyp = |ls: [f64; 3], sf: f64, sn: f64| GpHyperparameters {
        log_lengthscales: ls.iter().map(|l: &f64| l.ln()).collect(),
        log_signal_std: sf.ln(),
        log_noise_std: sn.ln(),
    };
    Gp::new(
        Mat::from_row_major(n, 3, x).unwrap(),
        Mat::from_row_major(n, 2, y).unwrap(),
        vec![
            hyp([0.8, 1.2, 1.5], 1.0, 0.1),
            hyp([1.0, 0.7, 3.0], 0.8, 0.2),
        ],
    )
    .unwrap()
}

fn input_gaussian() -> (Vec<f64>, Mat<f64>) {
    let m = vec![0.3, -0.2, 0.5];
    let s = Mat::from_rows(&[
        vec![0.20, 0.05, -0.03],
        vec![0.05, 0.15, 0.02],
        vec![-0.03, 0.02, 0.25],
    ])
    .unwrap();
    (m, s)
}

/// Mean, covariance (latent-variance diagonal included) and input–output covariance of the GP's
/// predictive distribution under a Gaussian input agree with 40k seeded Monte Carlo samples
/// (x ~ N(m, S), then f ~ GP predictive at x) within 4 standard errors.
#[test]
fn gp_moment_matching_agrees_with_monte_carlo() {
    let gp = test_gp();
    let (m, s) = input_gaussian();
    let mm = gp.moment_match(&m, &s).unwrap();
    let cross = mm.cross_covariance(&s).unwrap();
    let l = chol(&s);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let samples: Vec<Vec<f64>> = (0..40_000)
        .map(|_| {
            let x = sample_gaussian(&mut rng, &m, &l);
            let (mu, var) = gp.predict(&x).unwrap();
            let mut z = x;
            for (mu, v) in mu.iter().zip(var) {
                z.push(mu + v.sqrt() * standard_normal(&mut rng));
            }
            z
        })
        .collect();
    let mc = SampleMoments::new(&samples);
    let mut worst: f64 = 0.0;
    for a in 0..2 {
        worst = worst.max(assert_within_se(
            "mean",
            mm.mean[a],
            mc.mean[3 + a],
            mc.mean_se[3 + a],
            1e-9,
        ));
        for b in 0..2 {
            let (i, j) = (3 + a, 3 + b);
            worst = worst.max(assert_within_se(
                "cov",
                mm.cov[(a, b)],
                mc.cov[(i, j)],
                mc.cov_se[(i, j)],
                1e-9,
            ));
        }
        for q in 0..3 {
            let i = 3 + a;
            worst = worst.max(assert_within_se(
                "cross",
                cross[(q, a)],
                mc.cov[(q, i)],
                mc.cov_se[(q, i)],
                1e-9,
            ));
        }
    }
    eprintln!(
        "GP moment matching vs MC: mean {:?} vs {:?}; cov diag {:.4},{:.4} vs {:.4},{:.4}; worst |err|/se {worst:.2}",
        mm.mean,
        &mc.mean[3..],
        mm.cov[(0, 0)],
        mm.cov[(1, 1)],
        mc.cov[(3, 3)],
        mc.cov[(4, 4)]
    );
}

/// As the input covariance shrinks to zero the moment-matched Gaussian tends to the GP's
/// pointwise prediction (mean, latent variance) and the cross-covariance to zero.
#[test]
fn moment_matching_with_vanishing_input_variance_is_pointwise_prediction() {
    let gp = test_gp();
    let (m, _) = input_gaussian();
    let s = Mat::diag(&[1e-12, 1e-12, 1e-12]);
    let mm = gp.moment_match(&m, &s).unwrap();
    let (mu, var) = gp.predict(&m).unwrap();
    for a in 0..2 {
        assert!(
            (mm.mean[a] - mu[a]).abs() < 1e-9,
            "{} vs {}",
            mm.mean[a],
            mu[a]
        );
        assert!(
            (mm.cov[(a, a)] - var[a]).abs() < 1e-8,
            "{} vs {}",
            mm.cov[(a, a)],
            var[a]
        );
    }
    assert!(mm.cov[(0, 1)].abs() < 1e-8);
}

/// A mean or covariance of the wrong size is a dimension error.
#[test]
fn moment_matching_rejects_wrong_input_dimension() {
    let gp = test_gp();
    let s = Mat::identity(2);
    assert!(gp.moment_match(&[0.0, 0.0], &s).is_err());
    assert!(gp.moment_match(&[0.0, 0.0, 0.0], &s).is_err());
    let mm = gp
        .moment_match(&[0.0, 0.0, 0.0], &Mat::identity(3))
        .unwrap();
    assert!(mm.cross_covariance(&s).is_err());
    assert!(mm.cov.get(2, 0).is_none() && mm.cov.get(1, 1).is_some());
}

/// The constant-basis covariance evaluation (N² work in f64, derivatives through D × D moments)
/// gives the same values and the same derivatives with respect to m and S as evaluating every
/// term in dual numbers.
#[test]
fn constant_basis_covariance_matches_generic_evaluation_with_derivatives() {
    use crate::moment_matching::{moment_match_se, SeGpParts};
    use crate::scalar::{Dual, Scalar};
    let gp = test_gp();
    let (m, s) = input_gaussian();
    // Lanes 0–2 seed the mean, lanes 3–7 five covariance entries (symmetrically).
    let md: Vec<Dual<8>> = m
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual::variable(v, i))
        .collect();
    let mut sd: Mat<Dual<8>> = s.lift();
    for (lane, (p, q)) in [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2)]
        .into_iter()
        .enumerate()
    {
        sd[(p, q)] = Dual::variable(s[(p, q)], 3 + lane);
        sd[(q, p)] = sd[(p, q)];
    }
    let fast = gp.moment_match(&md, &sd).unwrap();
    let hypers = gp.hyperparameters();
    let mut inv_ls = Mat::zeros(2, 3);
    for (a, h) in hypers.iter().enumerate() {
        for q in 0..3 {
            inv_ls[(a, q)] = Dual::cst((-h.log_lengthscales[q]).exp());
        }
    }
    let signal: Vec<Dual<8>> = hypers
        .iter()
        .map(|h| Dual::cst(h.signal_variance()))
        .collect();
    let (inputs, beta) = (gp.inputs().lift(), gp.beta.lift());
    let parts = SeGpParts {
        inputs: &inputs,
        beta: &beta,
        inv_lengthscales: &inv_ls,
        signal_variance: &signal,
        inv_k: Some(&gp.inv_k),
        constant_basis: false,
    };
    let generic = moment_match_se(&parts, &md, &sd, None).unwrap();
    let mut worst: f64 = 0.0;
    let mut largest_derivative: f64 = 0.0;
    for (f, g) in fast.cov.as_slice().iter().zip(generic.cov.as_slice()) {
        worst = worst.max((f.re - g.re).abs());
        for lane in 0..8 {
            worst = worst.max((f.eps[lane] - g.eps[lane]).abs());
            largest_derivative = largest_derivative.max(g.eps[lane].abs());
        }
    }
    eprintln!("constant-basis vs generic covariance: worst difference {worst:.2e} (largest derivative {largest_derivative:.3})");
    assert!(worst < 1e-10, "{worst}");
    assert!(
        largest_derivative > 1e-2,
        "derivatives should be non-trivial"
    );
    assert_eq!(fast.mean, generic.mean);
}

/// A cache filled at one input, or by another model, is recomputed rather than reused: results
/// through a stale cache equal fresh ones, and a cache revisited at its own point gives the
/// same result again.
#[test]
fn moment_cache_is_reused_only_for_its_own_point_and_model() {
    use crate::moment_matching::{DynamicsModel, MomentCache};
    let gp = test_gp();
    let other = Gp::new(gp.inputs().clone(), gp.targets().clone(), {
        let mut h = gp.hyperparameters().to_vec();
        h[0].log_signal_std += 0.3;
        h
    })
    .unwrap();
    let (m, s) = input_gaussian();
    let m2 = vec![m[0] + 0.2, m[1], m[2]];
    let mut cache = MomentCache::default();
    let at_m = gp.moment_match_cached(&m, &s, &mut cache).unwrap();
    assert_eq!(gp.moment_match_cached(&m, &s, &mut cache).unwrap(), at_m);
    assert_eq!(
        gp.moment_match_cached(&m2, &s, &mut cache).unwrap(),
        gp.moment_match(&m2, &s).unwrap()
    );
    assert_eq!(
        other.moment_match_cached(&m2, &s, &mut cache).unwrap(),
        other.moment_match(&m2, &s).unwrap()
    );
    assert_ne!(
        other.moment_match(&m2, &s).unwrap(),
        gp.moment_match(&m2, &s).unwrap()
    );
}
