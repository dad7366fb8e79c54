//! PPO end to end: it learns to go round a ring, and a run stopped at a checkpoint and resumed
//! ends with the same weights and records as one that never stopped.

mod common;

use common::{assert_resume_is_exact, progress, ring, scratch, train};
use model_free::MfConfig;

/// CleanRL's PPO (the defaults, not the tuned preset: the test is of the algorithm) with `sets`.
fn config(sets: &[&str]) -> MfConfig {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    MfConfig::from_toml("algo = \"ppo\"\n[obs]\nnormalize = true\n", "test", &sets).expect("config")
}

#[test]
fn ppo_learns_to_drive_round_a_ring() {
    nn::threads::set_threads(1);
    let out = scratch("ppo-ring");
    // The first car: on the ring the racecar_gym car's untrained policy already circles without
    // touching a wall, which leaves nothing to learn.
    let c = config(&[
        "env.vehicle.preset=\"f1tenth_gym\"",
        "obs.rays=36",
        "run.steps=24576",
        "run.envs=4",
        "run.threads=1",
        "run.eval_every=4096",
        "run.eval_episodes=2",
        "ppo.rollout=128",
        "ppo.minibatches=8",
    ]);
    let steps = c.run.steps;
    train(c, &out, false, steps);
    let curve = progress(&out);
    let (first, best) = (curve[0], curve.iter().copied().fold(0.0, f32::max));
    // Driving straight from the start hits the outer wall within an eighth of a lap.
    assert!(
        best > 1.0 && best > first + 0.5,
        "evaluation progress {curve:?}"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_resumed_ppo_run_ends_exactly_as_an_uninterrupted_one() {
    nn::threads::set_threads(1);
    let sets = [
        "obs.rays=36",
        "run.steps=1024",
        "run.envs=2",
        "run.threads=1",
        "run.eval_every=512",
        "run.eval_episodes=1",
        "run.checkpoint_every=512",
        "run.log_every=256",
        "ppo.rollout=64",
        "ppo.minibatches=4",
        "ppo.epochs=2",
    ];
    let m = assert_resume_is_exact("ppo", || config(&sets), 1024, &["learner.json"]);
    assert!(m.iter().any(|r| r["learner"].get("policy_loss").is_some()));
}

#[test]
fn starting_over_a_run_without_resume_is_refused() {
    let out = scratch("ppo-twice");
    let sets = [
        "obs.rays=36",
        "run.envs=1",
        "ppo.rollout=16",
        "run.eval_episodes=1",
    ];
    train(config(&sets), &out, false, 16);
    let again =
        model_free::train::Trainer::new(config(&sets), ring(), ("ring", None), 0, &out, false, 16);
    let e = again.err().expect("refused").to_string();
    assert!(e.contains("--resume"), "{e}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn an_exported_policy_drives_exactly_as_its_checkpoint() {
    let out = scratch("ppo-export");
    let sets = [
        "obs.rays=36",
        "run.envs=2",
        "ppo.rollout=64",
        "run.eval_episodes=1",
    ];
    train(config(&sets), &out, false, 512);
    common::assert_export_drives_as_checkpoint(&out);
    // A run directory whose checkpoints were deleted after the export resolves to its policy.
    std::fs::remove_dir_all(out.join("checkpoints")).unwrap();
    let resolved = model_free::checkpoint::resolve(&out).unwrap();
    assert_eq!(resolved, out.join("policy"));
    std::fs::remove_dir_all(&out).ok();
}
