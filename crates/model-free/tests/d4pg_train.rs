//! D4PG end to end on the ring track (racing-track's in-memory annulus): a short run with small
//! networks (and 10× acme's learning rates, 4× its updates per step) learns to drive round it
//! (its evaluation progress rises far above that of the untrained policy, which hits the outer
//! wall within an eighth of a lap), and a run stopped at a checkpoint and resumed ends exactly as
//! one that never stopped (weights, both Adams, the replay, the generator and the update counter
//! of the hard target copies are restored); an exported policy holds the actor only and drives
//! as its checkpoint.

mod common;

use common::{assert_resume_is_exact, progress, scratch, train};
use model_free::MfConfig;

/// D4PG with 36 pooled rays, one simulator thread, and `sets`.
fn config(sets: &[&str]) -> MfConfig {
    common::ring_preset("d4pg", sets)
}

#[test]
fn d4pg_learns_to_drive_round_a_ring() {
    nn::threads::set_threads(1);
    let out = scratch("d4pg-ring");
    let c = config(&[
        "run.steps=24000",
        "run.envs=4",
        "run.eval_every=4000",
        "run.eval_episodes=2",
        "run.checkpoint_every=24000",
        "d4pg.policy_hidden=[64, 64]",
        "d4pg.critic_hidden=[64, 64]",
        "d4pg.batch=64",
        "d4pg.buffer=20000",
        "d4pg.min_replay=4000",
        "d4pg.updates_per_step=0.5",
        "d4pg.policy_lr=1e-3",
        "d4pg.critic_lr=1e-3",
    ]);
    train(c, &out, false, 24_000);
    let curve = progress(&out);
    println!("evaluation progress {curve:?}");
    // The first evaluation comes when learning starts: the untrained policy.
    common::assert_learned(&curve);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_resumed_d4pg_run_ends_exactly_as_an_uninterrupted_one() {
    nn::threads::set_threads(1);
    let sets = [
        "run.steps=1200",
        "run.envs=2",
        "run.eval_every=600",
        "run.eval_episodes=1",
        "run.checkpoint_every=600",
        "run.log_every=200",
        "d4pg.policy_hidden=[32]",
        "d4pg.critic_hidden=[32]",
        "d4pg.batch=32",
        "d4pg.buffer=1000",
        "d4pg.min_replay=200",
        "d4pg.updates_per_step=0.5",
        "d4pg.target_update_period=7",
    ];
    let m = assert_resume_is_exact(
        "d4pg",
        || config(&sets),
        1200,
        &["replay.bin", "learner.json", "experience.json"],
    );
    assert!(m.iter().any(|r| r["learner"].get("policy_loss").is_some()));
}

#[test]
fn an_exported_d4pg_policy_holds_its_actor_only_and_drives_as_its_checkpoint() {
    nn::threads::set_threads(1);
    let out = scratch("d4pg-export");
    let sets = [
        "run.envs=2",
        "run.eval_episodes=1",
        "d4pg.policy_hidden=[32]",
        "d4pg.critic_hidden=[32]",
        "d4pg.batch=32",
        "d4pg.min_replay=200",
    ];
    train(config(&sets), &out, false, 400);
    common::assert_export_drives_as_checkpoint(&out);
    std::fs::remove_dir_all(&out).ok();
}
