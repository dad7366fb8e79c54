use super::*;
use crate::testutil::standard_normal;

/// Data y = sin(3 x₀) + noise on [−2, 2]², independent of x₁.
fn relevance_data(n: usize, seed: u64) -> (Mat<f64>, Mat<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for _ in 0..n {
        let a = 4.0 * rng.random::<f64>() - 2.0;
        let b = 4.0 * rng.random::<f64>() - 2.0;
        x.extend([a, b]);
        y.push((3.0 * a).sin() + 0.05 * standard_normal(&mut rng));
    }
    (
        Mat::from_row_major(n, 2, x).unwrap(),
        Mat::from_row_major(n, 1, y).unwrap(),
    )
}

/// Automatic relevance determination: the fitted length-scale of the relevant input is short
/// (sin(3x) varies on a scale ~1/3) and that of the irrelevant input long; the noise level and a
/// held-out prediction are recovered too.
#[test]
fn fit_recovers_short_lengthscale_for_relevant_input_and_long_for_irrelevant() {
    let (x, y) = relevance_data(80, 7);
    let gp = Gp::fit(x, y, &GpFitConfig::default(), 11).unwrap();
    let h = &gp.hyperparameters()[0];
    let ls = h.lengthscales();
    eprintln!(
        "recovered length-scales {ls:?}, signal std {:.3}, noise std {:.4}",
        h.log_signal_std.exp(),
        h.log_noise_std.exp()
    );
    assert!(
        ls[0] > 0.1 && ls[0] < 1.2,
        "relevant length-scale {}",
        ls[0]
    );
    assert!(ls[1] > 5.0, "irrelevant length-scale {}", ls[1]);
    assert!(ls[1] > 10.0 * ls[0]);
    let noise = h.log_noise_std.exp();
    assert!(noise > 0.02 && noise < 0.1, "noise std {noise}");
    let (m, v) = gp.predict(&[0.4, -1.3]).unwrap();
    assert!(
        (m[0] - (1.2f64).sin()).abs() < 0.1,
        "prediction {} vs {}",
        m[0],
        (1.2f64).sin()
    );
    assert!(v[0] > 0.0 && v[0] < 0.05, "predictive variance {}", v[0]);
}

/// The analytic NLML gradient agrees with central finite differences in every log-parameter.
#[test]
fn nlml_gradient_matches_finite_differences() {
    let (x, y) = relevance_data(30, 3);
    let y: Vec<f64> = y.as_slice().to_vec();
    let theta = [0.2, -0.4, 0.3, -1.5];
    let hyp = GpHyperparameters::from_vec(&theta, 2).unwrap();
    let (_, grad) = negative_log_marginal_likelihood(&x, &y, &hyp).unwrap();
    let h = 1e-5;
    let mut worst: f64 = 0.0;
    for q in 0..theta.len() {
        let mut up = theta;
        let mut dn = theta;
        up[q] += h;
        dn[q] -= h;
        let fu =
            negative_log_marginal_likelihood(&x, &y, &GpHyperparameters::from_vec(&up, 2).unwrap())
                .unwrap()
                .0;
        let fd =
            negative_log_marginal_likelihood(&x, &y, &GpHyperparameters::from_vec(&dn, 2).unwrap())
                .unwrap()
                .0;
        let numeric = (fu - fd) / (2.0 * h);
        let rel = (grad[q] - numeric).abs() / numeric.abs().max(1e-3);
        worst = worst.max(rel);
        assert!(
            rel < 1e-6,
            "parameter {q}: analytic {} vs numeric {numeric}",
            grad[q]
        );
    }
    eprintln!("NLML gradient worst relative error {worst:.2e}");
}

/// Wrong shapes are errors that name the offending array, never panics.
#[test]
fn wrong_dimensions_are_reported() {
    let (x, y) = relevance_data(10, 1);
    let hyp = GpHyperparameters::from_vec(&[0.0, 0.0, 0.0, -2.0], 2).unwrap();
    let gp = Gp::new(x.clone(), y.clone(), vec![hyp.clone()]).unwrap();
    assert!(matches!(
        gp.predict(&[0.0]),
        Err(PilcoError::Dimension {
            expected: 2,
            found: 1,
            ..
        })
    ));
    let short = Mat::zeros(9, 1);
    assert!(matches!(
        Gp::new(x.clone(), short, vec![hyp.clone()]),
        Err(PilcoError::Dimension { .. })
    ));
    assert!(matches!(
        Gp::new(x, y, vec![hyp.clone(), hyp]),
        Err(PilcoError::Dimension { .. })
    ));
    assert!(GpHyperparameters::from_vec(&[0.0; 3], 2).is_err());
}

/// The curb penalty's gradient agrees with finite differences, and on almost noise-free linear
/// data (which without it drives σ_f/σ_ε and ℓ without bound) it keeps the fit near its (soft)
/// bounds.
#[test]
fn hyperparameter_curb_has_correct_gradient_and_bounds_the_fit() {
    let curb = HyperparameterCurb::default();
    let std = [0.7, 1.3];
    let theta = [4.0, -4.5, 6.0, -0.3];
    let (_, grad) = curb.penalty(&theta, &std);
    for q in 0..theta.len() {
        let (mut up, mut dn) = (theta, theta);
        up[q] += 1e-6;
        dn[q] -= 1e-6;
        let numeric = (curb.penalty(&up, &std).0 - curb.penalty(&dn, &std).0) / 2e-6;
        assert!(
            (grad[q] - numeric).abs() < 1e-5 * numeric.abs().max(1.0),
            "{q}: {} vs {numeric}",
            grad[q]
        );
    }
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = 40;
    let x: Vec<f64> = (0..2 * n)
        .map(|_| 2.0 * rng.random::<f64>() - 1.0)
        .collect();
    let y: Vec<f64> = (0..n)
        .map(|i| 0.5 * x[2 * i] + 1e-4 * standard_normal(&mut rng))
        .collect();
    let (x, y) = (
        Mat::from_row_major(n, 2, x).unwrap(),
        Mat::from_row_major(n, 1, y).unwrap(),
    );
    let fit = |curb| {
        let config = GpFitConfig {
            restarts: 1,
            curb,
            ..GpFitConfig::default()
        };
        let gp = Gp::fit(x.clone(), y.clone(), &config, 0).unwrap();
        let h = gp.hyperparameters()[0].clone();
        ((h.log_signal_std - h.log_noise_std).exp(), h.lengthscales())
    };
    let (snr_curbed, ls_curbed) = fit(Some(curb.clone()));
    let (snr_free, ls_free) = fit(None);
    eprintln!("signal/noise: curbed {snr_curbed:.0} (ls {ls_curbed:?}), free {snr_free:.0} (ls {ls_free:?})");
    assert!(
        snr_curbed < 2.0 * curb.max_signal_to_noise,
        "curbed SNR {snr_curbed}"
    );
    assert!(
        ls_curbed.iter().all(|l| *l < 2.0 * 100.0 * 0.6),
        "curbed length-scales {ls_curbed:?}"
    );
    assert!(
        snr_free > 100.0 * snr_curbed,
        "the curb should bind on this data: free SNR {snr_free}"
    );
}
