//! MPO end to end on the ring track (racing-track's in-memory annulus): a short run with small
//! networks learns to drive, and a run stopped at a checkpoint and resumed ends exactly where an
//! uninterrupted one does (weights, the three optimisers, the replay and the generator restored);
//! an exported policy holds the policy network only and drives as its checkpoint.

mod common;

use common::{assert_resume_is_exact, scratch, train};
use model_free::config::MfConfig;
use model_free::train::MetricsRecord;

/// A small, fast MPO: 36 pooled rays, 64-wide networks, 10 s training episodes, one simulator
/// thread, one update per agent step (the critic must keep up with the policy: at 0.25 it lags
/// and the policy drifts off again after learning to drive).
fn config(steps: u64, extra: &[&str]) -> MfConfig {
    let mut sets: Vec<String> = [
        "obs.rays=36",
        "env.train_time_limit=10.0",
        "run.envs=4",
        "run.threads=1",
        "run.eval_episodes=1",
        "run.log_every=1000",
        "mpo.policy_hidden=[64, 64]",
        "mpo.critic_hidden=[64, 64]",
        "mpo.batch=64",
        "mpo.samples=8",
        "mpo.buffer=50000",
        "mpo.min_replay=1000",
        "mpo.updates_per_step=1.0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.push(format!("run.steps={steps}"));
    sets.extend(extra.iter().map(|s| s.to_string()));
    MfConfig::load("mpo", &sets).expect("config")
}

#[test]
fn mpo_learns_to_drive_the_ring() {
    let steps = 16_000;
    let out = scratch("mpo-learns");
    train(
        config(
            steps,
            &["run.eval_every=8000", "run.checkpoint_every=16000"],
        ),
        &out,
        false,
        steps,
    );
    let run = eval::RunDir::open(&out).unwrap();
    let metrics = run.read_metrics::<MetricsRecord>().unwrap().records;
    for m in &metrics {
        let e = &m.episodes;
        println!(
            "step {}: {} episodes, return {:.1}",
            m.step, e.count, e.mean_return
        );
    }
    let curve = run.eval_curve().unwrap();
    println!("evaluations: {curve:?}");
    std::fs::remove_dir_all(&out).ok();
    // The first 1000 steps are uniformly random actions (before learning starts): they crash
    // within a few metres, ~8 reward (0.08 laps) per episode. Across seeds 0-7 the last 1000
    // steps return 108-157, and the final evaluation (40 s, the paper's protocol) drives 5.4-6.3
    // laps without touching a wall; a learner that never drives stays near 0.1 laps.
    let (first, last) = (&metrics[0].episodes, &metrics.last().unwrap().episodes);
    assert!(first.count > 0 && last.count > 0);
    assert!(
        last.mean_return > 5.0 * first.mean_return.max(1.0),
        "training return {} at the start, {} at the end",
        first.mean_return,
        last.mean_return
    );
    let progress = curve.last().unwrap().progress;
    assert!(progress > 2.0, "final evaluation progress {progress} laps");
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    let steps = 4_000;
    let config = || config(steps, &["run.eval_every=1000", "run.checkpoint_every=2000"]);
    let m = assert_resume_is_exact(
        "mpo",
        config,
        steps,
        &["learner.json", "experience.json", "replay.bin"],
    );
    let steps_logged: Vec<u64> = m.iter().map(|r| r["step"].as_u64().unwrap()).collect();
    assert_eq!(steps_logged, [1000, 2000, 3000, 4000]);
}

#[test]
fn an_exported_mpo_policy_holds_its_policy_only_and_drives_as_its_checkpoint() {
    nn::threads::set_threads(1);
    let out = scratch("mpo-export");
    let extra = [
        "run.envs=2",
        "mpo.policy_hidden=[32]",
        "mpo.critic_hidden=[32]",
        "mpo.batch=32",
        "mpo.min_replay=200",
    ];
    train(config(400, &extra), &out, false, 400);
    common::assert_export_drives_as_checkpoint(&out);
    std::fs::remove_dir_all(&out).ok();
}
