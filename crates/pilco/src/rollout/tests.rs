use super::*;
use crate::controller::{LinearController, RbfController};
use crate::gp::GpFitConfig;
use crate::testutil::standard_normal;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The toy plant x' = A x + B ũ: a position driven by a velocity driven by the action, plus a
/// decaying third state the action also excites.
fn plant(x: &[f64], u: f64) -> Vec<f64> {
    vec![
        x[0] + 0.3 * x[1],
        0.9 * x[1] + 0.5 * u,
        0.8 * x[2] + 0.2 * u,
    ]
}

/// A GP dynamics model fitted to 80 seeded transitions of the toy plant.
fn fitted_dynamics() -> Gp {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 80;
    let (mut inputs, mut targets) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let x = [
            2.0 * rng.random::<f64>() - 0.5,
            3.0 * rng.random::<f64>() - 1.5,
            2.0 * rng.random::<f64>() - 1.0,
        ];
        let u = 4.0 * rng.random::<f64>() - 2.0;
        let next = plant(&x, u);
        inputs.extend([x[0], x[1], x[2], u]);
        for q in 0..3 {
            targets.push(next[q] - x[q] + 0.01 * standard_normal(&mut rng));
        }
    }
    let config = GpFitConfig {
        restarts: 2,
        ..GpFitConfig::default()
    };
    let inputs = Mat::from_row_major(n, 4, inputs).unwrap();
    Gp::fit(
        inputs,
        Mat::from_row_major(n, 3, targets).unwrap(),
        &config,
        2,
    )
    .unwrap()
}

fn objective<'a>(
    gp: &'a Gp,
    sat: &'a SineSaturation,
    cost: &'a SaturatingCost,
) -> PolicyObjective<'a> {
    PolicyObjective {
        dynamics: gp,
        saturation: Some(sat),
        cost,
        initial: StateBelief {
            mean: vec![0.0; 3],
            cov: Mat::diag(&[0.01, 0.01, 0.01]),
        },
        horizon: 10,
    }
}

fn rbf_policy() -> RbfController {
    RbfController::random(1, 5, &[0.5, 0.0, 0.0], &[0.5, 0.5, 0.5], 3).unwrap()
}

/// Runs the true plant from the initial mean with the saturated policy; the summed true cost.
fn true_cost(policy: &impl Controller, sat: &SineSaturation, cost: &SaturatingCost) -> f64 {
    let mut x = vec![0.0; 3];
    let mut total = 0.0;
    for _ in 0..10 {
        let u = sat.apply(&policy.act(&x).unwrap()).unwrap();
        x = plant(&x, u[0]);
        total += cost.cost(&x).unwrap();
    }
    total
}

/// The forward-mode gradient of the 10-step expected cost with respect to all 43 parameters of a
/// 10-centre RBF policy (centres, targets, length-scales) agrees with central finite
/// differences. 43 parameters take two passes of [`GRADIENT_LANES`], so the second pass runs on
/// the dynamics model's cached `f64` work.
#[test]
fn policy_gradient_matches_central_finite_differences() {
    let gp = fitted_dynamics();
    let sat = SineSaturation::new(vec![2.0]).unwrap();
    let cost = SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap();
    let obj = objective(&gp, &sat, &cost);
    let mut policy = RbfController::random(1, 10, &[0.5, 0.0, 0.0], &[0.5, 0.5, 0.5], 3).unwrap();
    assert!(policy.num_params() > GRADIENT_LANES);
    // Non-trivial targets so the policy acts and every parameter matters, and length-scales
    // short enough that the 10 centres' kernel matrix is well conditioned (with unit
    // length-scales its tiny pseudo-noise makes the policy so steep that finite differences lose
    // their accuracy).
    let mut p = policy.params();
    for (k, v) in p.iter_mut().enumerate().skip(30).take(10) {
        *v = 0.8 * ((k as f64) * 1.3).sin();
    }
    for v in p.iter_mut().skip(40) {
        *v = 0.4f64.ln();
    }
    policy.set_params(&p).unwrap();
    let (value, grad) = obj.total_cost_and_gradient(&policy, &p).unwrap();
    let plain = obj.total_cost_with(&policy, &p).unwrap();
    assert!(
        (value - plain).abs() < 1e-12,
        "dual value {value} vs f64 value {plain}"
    );
    // h = 1e-4 balances truncation (O(h²)) against rounding noise (O(ε/h)) in the finite
    // differences: the relative error measured at h = 1e-3, 1e-4, 1e-5 was 6.1e-4, 6.7e-6, 2.0e-5,
    // dominated by the steep centre parameters (the second pass's parameters alone agree to
    // 1.6e-7 at h = 1e-3), so the residual is the finite differences', not the gradient's.
    let h = 1e-4;
    let fd: Vec<f64> = (0..p.len())
        .map(|k| {
            let (mut up, mut dn) = (p.clone(), p.clone());
            up[k] += h;
            dn[k] -= h;
            (obj.total_cost_with(&policy, &up).unwrap()
                - obj.total_cost_with(&policy, &dn).unwrap())
                / (2.0 * h)
        })
        .collect();
    let norm2: f64 = fd.iter().map(|v| v * v).sum();
    let diff2: f64 = grad.iter().zip(&fd).map(|(g, f)| (g - f).powi(2)).sum();
    for (k, (g, f)) in grad.iter().zip(&fd).enumerate() {
        // Each component to within 2e-5 of the gradient's norm (the finite differences' noise).
        assert!(
            (g - f).abs() < 2e-5 * norm2.sqrt(),
            "parameter {k}: forward mode {g} vs finite difference {f}"
        );
    }
    let rel = (diff2 / norm2).sqrt();
    eprintln!(
        "policy gradient: J = {value:.5}, |dJ/dθ| = {:.4}, relative error vs FD {rel:.2e}",
        norm2.sqrt()
    );
    assert!(rel < 2e-5);
    assert!(norm2.sqrt() > 1e-3, "gradient suspiciously small");
}

/// A few L-BFGS steps on the RBF policy lower the predicted expected cost of reaching the target,
/// and the optimised policy also does better on the true plant.
#[test]
fn policy_optimisation_lowers_expected_and_true_cost() {
    let gp = fitted_dynamics();
    let sat = SineSaturation::new(vec![2.0]).unwrap();
    let cost = SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap();
    let obj = objective(&gp, &sat, &cost);
    let mut policy = rbf_policy();
    let before = obj.total_cost_with(&policy, &policy.params()).unwrap();
    let true_before = true_cost(&policy, &sat, &cost);
    let config = LbfgsConfig {
        max_iters: 15,
        ..LbfgsConfig::default()
    };
    let min = obj.optimize_controller(&mut policy, &config).unwrap();
    let after = obj.total_cost_with(&policy, &policy.params()).unwrap();
    let true_after = true_cost(&policy, &sat, &cost);
    eprintln!(
        "policy optimisation ({} iters): expected cost {before:.4} -> {after:.4}, true cost {true_before:.4} -> {true_after:.4}",
        min.iters
    );
    assert!((after - min.value).abs() < 1e-12);
    assert!(after < 0.7 * before, "expected cost {before} -> {after}");
    assert!(
        true_after < 0.7 * true_before,
        "true cost {true_before} -> {true_after}"
    );
    let final_belief = obj.predict_trajectory(&policy).unwrap().pop().unwrap();
    assert!(
        (final_belief.mean[0] - 1.0).abs() < 0.3,
        "final position {}",
        final_belief.mean[0]
    );
}

/// Mismatched state or action dimensions between model, policy, saturation and cost are errors.
#[test]
fn objective_rejects_mismatched_dimensions() {
    let gp = fitted_dynamics();
    let sat = SineSaturation::new(vec![2.0]).unwrap();
    let cost = SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap();
    let obj = objective(&gp, &sat, &cost);
    let two_actions = LinearController::new(&Mat::zeros(2, 3), &[0.0, 0.0]).unwrap();
    assert!(matches!(
        obj.validate(&two_actions),
        Err(PilcoError::Dimension {
            expected: 5,
            found: 4,
            ..
        })
    ));
    let policy = rbf_policy();
    assert!(obj.total_cost_and_gradient(&policy, &[0.0; 3]).is_err());
    let wide_sat = SineSaturation::new(vec![1.0, 1.0]).unwrap();
    let bad = PolicyObjective {
        saturation: Some(&wide_sat),
        ..obj.clone()
    };
    assert!(bad.validate(&policy).is_err());
}

/// The same objective with a FITC dynamics model (40 inducing inputs for the 80 transitions)
/// predicts nearly the same expected cost as with the exact GP.
#[test]
fn objective_with_sparse_dynamics_matches_exact_dynamics() {
    let gp = fitted_dynamics();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let rows: Vec<usize> = (0..40).map(|_| rng.random_range(0..80)).collect();
    let mut inducing = Mat::zeros(40, 4);
    for (r, &i) in rows.iter().enumerate() {
        for j in 0..4 {
            inducing[(r, j)] = gp.inputs()[(i, j)] + 1e-3 * r as f64;
        }
    }
    let sparse = crate::sparse_gp::SparseGp::from_gp(&gp, inducing).unwrap();
    let sat = SineSaturation::new(vec![2.0]).unwrap();
    let cost = SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap();
    let exact_obj = objective(&gp, &sat, &cost);
    let sparse_obj = PolicyObjective {
        dynamics: &sparse,
        saturation: Some(&sat),
        cost: &cost,
        initial: exact_obj.initial.clone(),
        horizon: 10,
    };
    let mut policy = rbf_policy();
    let mut p = policy.params();
    for (k, v) in p.iter_mut().enumerate().skip(15).take(5) {
        *v = 0.8 * ((k as f64) * 1.3).sin();
    }
    policy.set_params(&p).unwrap();
    let j_exact = exact_obj.total_cost_with(&policy, &p).unwrap();
    let (j_sparse, grad) = sparse_obj.total_cost_and_gradient(&policy, &p).unwrap();
    eprintln!("expected cost: exact GP {j_exact:.4}, FITC {j_sparse:.4}");
    assert!(
        (j_exact - j_sparse).abs() < 0.05 * j_exact,
        "{j_exact} vs {j_sparse}"
    );
    assert!(grad.iter().all(|g| g.is_finite()));
}
