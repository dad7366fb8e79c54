use super::*;
use crate::controller::RbfController;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The toy plant of the rollout tests: position, velocity driven by the action, a decaying state.
fn plant(x: &[f64], u: f64) -> Vec<f64> {
    vec![
        x[0] + 0.3 * x[1],
        0.9 * x[1] + 0.5 * u,
        0.8 * x[2] + 0.2 * u,
    ]
}

fn learner(seed: u64) -> Pilco<RbfController> {
    let policy = RbfController::random(1, 5, &[0.5, 0.0, 0.0], &[0.5, 0.5, 0.5], seed).unwrap();
    let params = PilcoParams {
        horizon: 10,
        gp_fit: GpFitConfig {
            restarts: 2,
            ..GpFitConfig::default()
        },
        policy_optimiser: LbfgsConfig {
            max_iters: 15,
            ..LbfgsConfig::default()
        },
        seed,
        ..PilcoParams::default()
    };
    Pilco::new(
        policy,
        Some(SineSaturation::new(vec![2.0]).unwrap()),
        SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap(),
        StateBelief {
            mean: vec![0.0; 3],
            cov: Mat::diag(&[0.01, 0.01, 0.01]),
        },
        params,
    )
    .unwrap()
}

/// Runs a 10-step episode from the origin, recording it; `random` draws actions uniformly in
/// [−2, 2] instead of asking the learner. Returns the summed true cost.
fn episode(pilco: &mut Pilco<RbfController>, random: Option<&mut ChaCha8Rng>) -> f64 {
    let cost = SaturatingCost::with_widths(vec![1.0, 0.0, 0.0], &[0.4, 1.0, 1.0]).unwrap();
    let mut x = vec![0.0; 3];
    let mut total = 0.0;
    let mut random = random;
    for _ in 0..10 {
        let u = match random.as_deref_mut() {
            Some(rng) => vec![4.0 * rng.random::<f64>() - 2.0],
            None => pilco.act(&x).unwrap(),
        };
        let next = plant(&x, u[0]);
        pilco.add_transition(&x, &u, &next).unwrap();
        total += cost.cost(&next).unwrap();
        x = next;
    }
    total
}

/// The whole loop from one random episode: after two learning iterations the policy's true
/// episode cost is well below the random episode's, and the learner is deterministic given its
/// seed (two runs end with bit-identical policy parameters).
#[test]
fn pilco_loop_learns_to_reach_the_target_deterministically() {
    let run = || {
        let mut pilco = learner(4);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let random_cost = episode(&mut pilco, Some(&mut rng));
        let mut costs = Vec::new();
        for _ in 0..2 {
            pilco.learn().unwrap();
            costs.push(episode(&mut pilco, None));
        }
        (random_cost, costs, pilco)
    };
    let (random_cost, costs, pilco) = run();
    eprintln!(
        "PILCO loop: random episode cost {random_cost:.3}, learned episodes {costs:?}, N = {}",
        pilco.num_transitions()
    );
    assert_eq!(pilco.num_transitions(), 30);
    assert!(
        costs[1] < 0.6 * random_cost,
        "cost {random_cost} -> {costs:?}"
    );
    let (_, _, again) = run();
    assert_eq!(pilco.controller().params(), again.controller().params());
    let predicted = pilco.predicted_trajectory().unwrap();
    assert_eq!(predicted.len(), 11);
}

/// Misuse is reported: optimising before fitting, fitting without data, wrong transition sizes.
#[test]
fn pilco_reports_misuse() {
    let mut pilco = learner(0);
    assert!(matches!(
        pilco.optimize_policy(),
        Err(PilcoError::Empty { .. })
    ));
    assert!(matches!(
        pilco.fit_dynamics(),
        Err(PilcoError::Empty { .. })
    ));
    assert!(matches!(
        pilco.add_transition(&[0.0; 3], &[0.0, 1.0], &[0.0; 3]),
        Err(PilcoError::Dimension {
            expected: 1,
            found: 2,
            ..
        })
    ));
    assert!(pilco.add_transition(&[0.0; 2], &[0.0], &[0.0; 3]).is_err());
    let bad_cost = SaturatingCost::with_widths(vec![0.0; 2], &[1.0, 1.0]).unwrap();
    let policy = RbfController::random(1, 2, &[0.0; 3], &[1.0; 3], 0).unwrap();
    let init = StateBelief {
        mean: vec![0.0; 3],
        cov: Mat::identity(3),
    };
    assert!(Pilco::new(policy, None, bad_cost, init, PilcoParams::default()).is_err());
}
