use super::*;
use crate::testutil::{check_model_against_monte_carlo, standard_normal};

/// `n` noisy samples of two functions of three inputs on [−1.5, 1.5]³.
fn data(n: usize, seed: u64) -> (Mat<f64>, Mat<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let p: Vec<f64> = (0..3).map(|_| 3.0 * rng.random::<f64>() - 1.5).collect();
        y.push(p[0].sin() + 0.5 * p[1] * p[2] + 0.05 * standard_normal(&mut rng));
        y.push((p[1] - p[0]).cos() + 0.05 * standard_normal(&mut rng));
        x.extend(p);
    }
    (
        Mat::from_row_major(n, 3, x).unwrap(),
        Mat::from_row_major(n, 2, y).unwrap(),
    )
}

fn hypers() -> Vec<GpHyperparameters> {
    let h = |ls: [f64; 3], sf: f64, sn: f64| GpHyperparameters {
        log_lengthscales: ls.iter().map(|l: &f64| l.ln()).collect(),
        log_signal_std: sf.ln(),
        log_noise_std: sn.ln(),
    };
    vec![h([0.8, 1.2, 1.5], 1.0, 0.1), h([1.0, 0.7, 3.0], 0.8, 0.2)]
}

/// With every training input as an inducing input FITC is exact: its predictions equal the exact
/// GP's.
#[test]
fn fitc_with_all_training_inputs_equals_exact_gp() {
    let (x, y) = data(25, 1);
    let exact = Gp::new(x.clone(), y.clone(), hypers()).unwrap();
    let sparse = SparseGp::from_gp(&exact, x).unwrap();
    let mut worst: f64 = 0.0;
    for probe in [[0.1, -0.3, 0.7], [1.2, 0.4, -1.0], [-2.0, 0.0, 0.5]] {
        let (me, ve) = exact.predict(&probe).unwrap();
        let (ms, vs) = sparse.predict(&probe).unwrap();
        for a in 0..2 {
            worst = worst.max((me[a] - ms[a]).abs()).max((ve[a] - vs[a]).abs());
        }
    }
    eprintln!("FITC(M = N) vs exact GP: worst prediction difference {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
}

/// Moment matching through a FITC model with 12 inducing inputs for 60 points agrees with Monte
/// Carlo through the same model's predictive distribution.
#[test]
fn fitc_moment_matching_agrees_with_monte_carlo() {
    let (x, y) = data(60, 2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let inducing = select_rows(&x, &random_subset(60, 12, &mut rng));
    let sparse = SparseGp::new(&x, &y, inducing, hypers()).unwrap();
    let m = [0.3, -0.2, 0.5];
    let s = Mat::from_rows(&[
        vec![0.20, 0.05, -0.03],
        vec![0.05, 0.15, 0.02],
        vec![-0.03, 0.02, 0.25],
    ])
    .unwrap();
    let worst = check_model_against_monte_carlo(&sparse, &m, &s, 40_000, 4);
    eprintln!("FITC moment matching vs MC: worst |err|/se {worst:.2}");
}

/// Fitting on a subset with 40 random inducing inputs for 400 points still predicts the
/// underlying functions.
#[test]
fn fitted_fitc_predicts_the_underlying_function() {
    let (x, y) = data(400, 5);
    let config = SparseGpFitConfig {
        num_inducing: 40,
        max_fit_points: 80,
        gp: GpFitConfig {
            restarts: 1,
            ..GpFitConfig::default()
        },
    };
    let sparse = SparseGp::fit(&x, &y, &config, 6).unwrap();
    assert_eq!(sparse.inducing_inputs().rows(), 40);
    let mut worst: f64 = 0.0;
    for probe in [[0.1, -0.3, 0.7], [1.0, 0.4, -1.0], [-0.8, 0.9, 0.2]] {
        let (mu, _) = sparse.predict(&probe).unwrap();
        let truth = [
            probe[0].sin() + 0.5 * probe[1] * probe[2],
            (probe[1] - probe[0]).cos(),
        ];
        for a in 0..2 {
            worst = worst.max((mu[a] - truth[a]).abs());
        }
    }
    eprintln!("fitted FITC (M = 40, N = 400): worst error vs true function {worst:.3}");
    assert!(worst < 0.1, "{worst}");
    assert!(SparseGp::new(&x, &y, Mat::zeros(3, 2), hypers()).is_err());
}

/// At PILCO's signal-to-noise bound (500), on a few hundred transitions along one smooth
/// trajectory (consecutive states of a car are close, so K_mn's rows are nearly dependent) as a
/// racing run has when it turns sparse, FITC still factors: K_mm + K_mn Λ⁻¹ K_nm is
/// numerically singular there, so it is never formed.
#[test]
fn fitc_holds_at_the_noise_bound_on_one_trajectory() {
    let quiet = |sf: f64| GpHyperparameters {
        log_lengthscales: [3.0f64, 3.0, 3.0].iter().map(|l| l.ln()).collect(),
        log_signal_std: sf.ln(),
        log_noise_std: (sf / 500.0).ln(),
    };
    let hypers = vec![quiet(1.0), quiet(0.8)];
    let n = 400;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for t in 0..n {
        let t = t as f64;
        let p = [(0.01 * t).sin(), (0.013 * t).cos(), 0.002 * t];
        y.push(p[0] + 0.3 * p[1]);
        y.push(p[2] - p[1]);
        x.extend(p);
    }
    let x = Mat::from_row_major(n, 3, x).unwrap();
    let y = Mat::from_row_major(n, 2, y).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let inducing = select_rows(&x, &random_subset(n, 150, &mut rng));
    let sparse = SparseGp::new(&x, &y, inducing, hypers).unwrap();
    for probe in [x.row(17).to_vec(), x.row(301).to_vec()] {
        let (m, v) = sparse.predict(&probe).unwrap();
        let truth = [probe[0] + 0.3 * probe[1], probe[2] - probe[1]];
        for a in 0..2 {
            assert!((m[a] - truth[a]).abs() < 1e-2, "{m:?} vs {truth:?}");
            assert!(v[a].is_finite() && v[a] > 0.0, "{v:?}");
        }
    }
}
