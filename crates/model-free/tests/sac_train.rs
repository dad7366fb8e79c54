//! SAC end to end on the ring track (racing-track's in-memory annulus): a short run with small
//! networks learns to drive round it (its evaluation progress rises far above that of the
//! untrained policy, which hits the outer wall within an eighth of a lap), and a run stopped at a
//! checkpoint and resumed ends exactly as one that never stopped (weights, the three Adams, the
//! replay, the generator and the update counter are restored).

mod common;

use common::{assert_resume_is_exact, progress, scratch, train};
use model_free::MfConfig;

/// SAC with 36 pooled rays, one simulator thread, and `sets`.
fn config(sets: &[&str]) -> MfConfig {
    common::ring_preset("sac", sets)
}

#[test]
fn sac_learns_to_drive_round_a_ring() {
    nn::threads::set_threads(1);
    let out = scratch("sac-ring");
    let c = config(&[
        "run.steps=24000",
        "run.envs=4",
        "run.eval_every=2000",
        "run.eval_episodes=2",
        "run.checkpoint_every=24000",
        "sac.hidden=[64, 64]",
        "sac.batch=64",
        "sac.buffer=20000",
        "sac.learning_starts=2000",
    ]);
    train(c, &out, false, 24_000);
    let curve = progress(&out);
    println!("evaluation progress {curve:?}");
    // The first evaluation comes when learning starts: the untrained policy.
    common::assert_learned(&curve);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_resumed_sac_run_ends_exactly_as_an_uninterrupted_one() {
    nn::threads::set_threads(1);
    let sets = [
        "run.steps=1200",
        "run.envs=2",
        "run.eval_every=600",
        "run.eval_episodes=1",
        "run.checkpoint_every=600",
        "run.log_every=200",
        "sac.hidden=[32]",
        "sac.batch=32",
        "sac.buffer=1000",
        "sac.learning_starts=200",
        "sac.policy_frequency=3",
    ];
    let m = assert_resume_is_exact(
        "sac",
        || config(&sets),
        1200,
        &["replay.bin", "learner.json", "experience.json"],
    );
    assert!(m.iter().any(|r| r["learner"].get("actor_loss").is_some()));
}

#[test]
fn an_exported_sac_policy_drives_exactly_as_its_checkpoint() {
    let out = scratch("sac-export");
    let sets = [
        "run.envs=2",
        "run.eval_episodes=1",
        "sac.hidden=[32]",
        "sac.batch=32",
        "sac.learning_starts=200",
    ];
    train(config(&sets), &out, false, 400);
    common::assert_export_drives_as_checkpoint(&out);
    std::fs::remove_dir_all(&out).ok();
}
