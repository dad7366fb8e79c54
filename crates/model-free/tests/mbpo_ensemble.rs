//! MBPO's dynamics ensemble on a toy linear-Gaussian system `y = A x + ε`, `ε ~ N(0, σ²)`:
//! its predicted variance matches σ² on inputs it never saw, its members bootstrap apart, the
//! elites are the members of lowest holdout MSE, and a fit keeps each member's bootstrap for all
//! its epochs.

use model_free::ensemble::{Ensemble, EnsembleParams, FitReport};
use nn::{ParamStore, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SIGMA: f32 = 0.1;
const A: [[f32; 3]; 2] = [[1.0, -2.0, 0.5], [0.3, 0.8, -1.5]];

/// `n` samples of the toy system: `x ~ U(−1, 1)³`, `y = A x + ε`.
fn toy(n: usize, rng: &mut ChaCha8Rng) -> (Tensor, Tensor) {
    let x = Tensor::uniform([n, 3], -1.0, 1.0, rng);
    let noise = Tensor::randn([n, 2], SIGMA, rng);
    let y = x
        .data()
        .chunks_exact(3)
        .zip(noise.data().chunks_exact(2))
        .flat_map(|(x, e)| {
            A.iter()
                .zip(e)
                .map(|(row, e)| row.iter().zip(x).map(|(a, x)| a * x).sum::<f32>() + e)
                .collect::<Vec<_>>()
        })
        .collect();
    (x, Tensor::from_vec(y, [n, 2]))
}

/// A small ensemble of `members`, `elites` fitted once on `n` toy samples.
fn fitted(
    params: EnsembleParams,
    n: usize,
    seed: u64,
) -> (Ensemble, ParamStore, FitReport, ChaCha8Rng) {
    nn::threads::set_threads(1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut store = ParamStore::new();
    let mut model = Ensemble::new(&mut store, "model", (3, 2), &params, &mut rng);
    let (x, y) = toy(n, &mut rng);
    let report = model.fit(&mut store, &x, &y, &mut rng).unwrap();
    (model, store, report, rng)
}

fn small(members: usize, elites: usize) -> EnsembleParams {
    EnsembleParams {
        members,
        elites,
        hidden: vec![32, 32],
        weight_decay: vec![2.5e-5, 5e-5, 1e-4],
        ..EnsembleParams::default()
    }
}

#[test]
fn the_predicted_variance_matches_the_noise_on_unseen_inputs() {
    let params = EnsembleParams {
        // Keep every improvement, so that the restored snapshot is the best epoch's.
        improvement: 1e-6,
        patience: 30,
        max_epochs: 300,
        ..small(3, 2)
    };
    let (model, store, report, mut rng) = fitted(params, 2000, 1);
    let (x, y) = toy(1000, &mut rng);
    for &m in model.elites() {
        let (mu, logvar) = model.predict(&store, m, &x);
        let var = logvar.data().iter().map(|v| v.exp()).sum::<f32>() / logvar.numel() as f32;
        let ratio = var / (SIGMA * SIGMA);
        let se: f32 = mu
            .data()
            .iter()
            .zip(y.data())
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        let mse = se / y.numel() as f32;
        println!(
            "member {m}: predicted variance / σ² = {ratio:.3}, test MSE / σ² = {:.3}, {} epochs",
            mse / (SIGMA * SIGMA),
            report.epochs
        );
        assert!((0.8..=1.2).contains(&ratio), "variance ratio {ratio}");
        assert!(mse < 1.2 * SIGMA * SIGMA, "test MSE {mse}");
    }
}

#[test]
fn members_bootstrap_apart_and_the_elites_are_the_best_by_holdout_mse() {
    let (model, _, report, _) = fitted(small(7, 5), 600, 2);
    let mse = &report.holdout_mse;
    println!("holdout MSE {mse:?}, elites {:?}", report.elites);
    for i in 0..7 {
        for j in 0..i {
            assert_ne!(mse[i], mse[j], "members {i} and {j} ended alike");
        }
    }
    let mut order: Vec<usize> = (0..7).collect();
    order.sort_by(|&a, &b| mse[a].total_cmp(&mse[b]));
    assert_eq!(report.elites, order[..5]);
    assert_eq!(model.elites(), &order[..5]);
    let worst = mse[order[6]];
    assert!(report.elites.iter().all(|&e| mse[e] <= worst));
}

#[test]
fn a_fit_keeps_each_members_bootstrap_for_all_its_epochs() {
    let params = EnsembleParams {
        max_epochs: 8,
        patience: 100,
        ..small(4, 2)
    };
    let (_, _, report, _) = fitted(params, 500, 3);
    let first = &report.bootstrap[0];
    assert_eq!(report.epochs, 8);
    assert_eq!(report.bootstrap.len(), 8);
    for (e, epoch) in report.bootstrap.iter().enumerate() {
        assert_eq!(epoch, first, "epoch {e} trained on other samples");
    }
    // Each member has its own bootstrap.
    for i in 0..4 {
        for j in 0..i {
            assert_ne!(first[i], first[j], "members {i} and {j} share a bootstrap");
        }
    }
}

#[test]
fn bad_ensemble_settings_are_named() {
    let e = EnsembleParams {
        elites: 8,
        ..EnsembleParams::default()
    };
    assert!(e
        .validate("mbpo.model")
        .unwrap_err()
        .contains("mbpo.model.elites"));
    let e = EnsembleParams {
        weight_decay: vec![0.0; 2],
        ..EnsembleParams::default()
    };
    let msg = e.validate("mbpo.model").unwrap_err();
    assert!(msg.contains("mbpo.model.weight_decay"), "{msg}");
}
