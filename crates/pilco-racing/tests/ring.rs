//! PILCO on the ring track `Track::ring(3.8, 6.2, 0.05)` (centreline radius 5 m, 1.2 m either
//! side): small settings so that each test stays well under a minute in the test profile.

use std::path::PathBuf;
use std::sync::Arc;

use pilco_racing::config::TrainStart;
use pilco_racing::learner::{LearnState, Learner};
use pilco_racing::{PilcoConfig, Trainer};
use racing_sim::Track;

fn ring() -> Arc<Track> {
    Arc::new(Track::ring(3.8, 6.2, 0.05).unwrap())
}

fn small_config() -> PilcoConfig {
    let mut c = PilcoConfig::load_stack(&["pilco".into()], &[]).unwrap();
    c.env.lidar.n_rays = 16;
    c.learn.initial_episodes = 2;
    c.learn.episode_steps = 30;
    c.learn.horizon = 20;
    c.learn.train_start = TrainStart::Grid;
    c.learn.basis_functions = 8;
    c.learn.policy_iters = 10;
    c.learn.gp_restarts = 1;
    c.learn.gp_iters = 60;
    c.run.eval_episodes = 1;
    c.run.eval_every = 100;
    c
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pilco-racing-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// After a couple of iterations the model's predicted episode cost is close to the real
/// episode's: on each of the second and third iterations the per-step gap over the horizon
/// (costs lie in [0, 1]) is below 0.4. At these sizes the prediction is pessimistic (measured
/// gaps 0.18, 0.37, 0.17, the prediction above the real cost each time): the GP's uncertainty
/// spreads the predicted state over costlier places than the car visits.
#[test]
fn the_predicted_cost_tracks_the_real_cost_on_the_ring() {
    let config = small_config();
    let horizon = config.learn.horizon as f64;
    let mut learner = Learner::new(config, ring(), 0).unwrap();
    let mut state = LearnState::default();
    for _ in 0..2 {
        learner.random_episode(&mut state).unwrap();
    }
    let mut gaps = Vec::new();
    for _ in 0..3 {
        let m = learner.iterate(&mut state).unwrap();
        eprintln!(
            "iteration {}: predicted {:.3}, real {:.3}, {} steps",
            m.iteration, m.predicted_cost, m.episode.cost, m.episode.steps
        );
        gaps.push((m.predicted_cost - m.episode.cost).abs() / horizon);
    }
    let late = &gaps[1..];
    assert!(
        late.iter().all(|g| *g < 0.4),
        "per-step gaps between predicted and real cost {gaps:?}"
    );
}

/// A run stopped after its first learning iteration and resumed reaches exactly the state of
/// an uninterrupted run: the same transitions, policy parameters and counters.
#[test]
fn a_resumed_run_continues_exactly() {
    let config = small_config();
    let budget = 100;
    let whole = temp_dir("whole");
    let mut uninterrupted = Trainer::new(
        config.clone(),
        ring(),
        ("ring", None),
        3,
        &whole,
        false,
        budget,
    )
    .unwrap();
    uninterrupted.run(budget, |_| {}).unwrap();
    let metrics: Vec<serde_json::Value> = uninterrupted.run_dir().read_metrics().unwrap().records;
    let after_first: Vec<u64> = metrics
        .iter()
        .filter(|m| m.get("iteration").is_some())
        .map(|m| m["steps"].as_u64().unwrap())
        .collect();
    assert!(
        after_first.len() >= 2,
        "the run must span two iterations: {after_first:?}"
    );

    let parts = temp_dir("parts");
    let mut first = Trainer::new(
        config.clone(),
        ring(),
        ("ring", None),
        3,
        &parts,
        false,
        after_first[0],
    )
    .unwrap();
    first.run(after_first[0], |_| {}).unwrap();
    assert_eq!(first.state().iterations, 1);
    drop(first);
    let mut resumed =
        Trainer::new(config, ring(), ("ring", None), 3, &parts, true, budget).unwrap();
    assert_eq!(resumed.state().iterations, 1, "resumed from the checkpoint");
    resumed.run(budget, |_| {}).unwrap();
    assert!(resumed.state().iterations >= 2);
    assert_eq!(resumed.state(), uninterrupted.state());
    std::fs::remove_dir_all(&whole).unwrap();
    std::fs::remove_dir_all(&parts).unwrap();
}

/// `eval` reads a checkpoint back as a driver; a checkpoint from before the first iteration is
/// refused with a message saying so.
#[test]
fn a_checkpoint_reads_back_as_a_policy() {
    let config = small_config();
    let dir = temp_dir("policy");
    let mut t = Trainer::new(config, ring(), ("ring", None), 1, &dir, false, 1).unwrap();
    t.run(1, |_| {}).unwrap();
    let e = pilco_racing::checkpoint::LoadedPolicy::read(&dir, ring())
        .err()
        .expect("no policy yet")
        .to_string();
    assert!(e.contains("holds no policy yet"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
