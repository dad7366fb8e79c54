//! MBPO end to end on the ring track: its rollout schedule and batch split, that with
//! `real_ratio = 1` it is this crate's SAC update for update, that a short run fits the model,
//! rolls it out (growing the model buffer when `k` grows, never flushing it) and evaluates, that
//! a resumed run ends exactly as one that never stopped, and that its export drives as it does.

mod common;

use std::path::Path;

use common::{assert_resume_is_exact, metrics, progress, scratch, train};
use model_free::mbpo::{mixed_batch, MbpoParams};
use model_free::replay::Replay;
use model_free::MfConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// MBPO with 36 pooled rays, one simulator thread, a small model and SAC, and `sets`.
fn config(sets: &[&str]) -> MfConfig {
    let mut all = vec![
        "run.envs=2",
        "run.eval_episodes=1",
        "sac.hidden=[32]",
        "sac.batch=32",
        "sac.buffer=5000",
        "sac.learning_starts=300",
        "mbpo.updates_per_step=1",
        "mbpo.rollouts=100",
        "mbpo.retain=2",
        "mbpo.model.members=3",
        "mbpo.model.elites=2",
        "mbpo.model.hidden=[32, 32]",
        "mbpo.model.weight_decay=[2.5e-5, 5e-5, 1e-4]",
        "mbpo.model.max_epochs=5",
    ];
    all.extend(sets);
    common::ring_preset("mbpo", &all)
}

#[test]
fn the_rollout_length_follows_the_schedule() {
    let p = MbpoParams {
        rollout_schedule: [2, 6, 1, 5],
        ..MbpoParams::default()
    };
    let k: Vec<usize> = (0..9).map(|e| p.rollout_length(e)).collect();
    // Up to e_min k_min, then ⌊1 + (e − 2)⌋, from e_max on k_max.
    assert_eq!(k, [1, 1, 1, 2, 3, 4, 5, 5, 5]);
    let p = MbpoParams {
        rollout_schedule: [20, 100, 1, 15],
        ..MbpoParams::default()
    };
    // Hopper's: ⌊1 + 14·(60 − 20)/80⌋ = 8.
    assert_eq!(p.rollout_length(60), 8);
}

#[test]
fn a_batch_of_256_at_five_percent_is_13_real_and_243_model_rows() {
    let p = MbpoParams::default();
    assert_eq!(p.split(256), (13, 243));
    let (mut real, mut model) = (Replay::new(1, 100), Replay::new(1, 100));
    for i in 0..50 {
        real.push(&[i as f32], [0.0, 0.0], 1.0, 0.99, &[0.0]);
        model.push(&[i as f32], [0.0, 0.0], -1.0, 0.99, &[0.0]);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let b = mixed_batch(&real, &model, p.split(256), &mut rng);
    let r = b.rewards.data();
    assert_eq!(r.len(), 256);
    assert_eq!(r.iter().filter(|&&v| v == 1.0).count(), 13);
    assert!(r[..13].iter().all(|&v| v == 1.0) && r[13..].iter().all(|&v| v == -1.0));
    assert_eq!(b.obs.dims(), &[256, 1]);
    // Before the first rollout the batch is all real.
    let b = mixed_batch(&real, &Replay::new(1, 10), p.split(256), &mut rng);
    assert!(b.rewards.data().iter().all(|&v| v == 1.0));
}

/// The SAC tensors (all but the model's) of a run's last checkpoint.
fn sac_tensors(dir: &Path, step: u64) -> Vec<(String, Vec<f32>)> {
    let path = dir.join(format!("checkpoints/step-{step:010}/weights.safetensors"));
    nn::checkpoint::load_tensors(&path)
        .unwrap()
        .into_iter()
        .filter(|(k, _)| !k.starts_with("model"))
        .map(|(k, t)| (k, t.data().to_vec()))
        .collect()
}

#[test]
fn with_only_real_data_mbpo_is_sac_update_for_update() {
    nn::threads::set_threads(1);
    let budget = 800;
    let run = ["run.eval_every=400", "run.checkpoint_every=800"];
    let sac_sets = [
        "sac.hidden=[32]",
        "sac.batch=32",
        "sac.buffer=5000",
        "sac.learning_starts=300",
        "sac.updates_per_step=2",
    ];
    let sac_out = scratch("mbpo-vs-sac-sac");
    let mut sets = vec!["run.envs=2", "run.eval_episodes=1"];
    sets.extend(run.iter().chain(&sac_sets));
    train(common::ring_preset("sac", &sets), &sac_out, false, budget);
    let mut tensors = Vec::new();
    for ratio in ["1.0", "0.5"] {
        let out = scratch(&format!("mbpo-vs-sac-{ratio}"));
        let real = format!("mbpo.real_ratio={ratio}");
        let mut sets = vec!["mbpo.updates_per_step=2", real.as_str()];
        sets.extend(run);
        train(config(&sets), &out, false, budget);
        tensors.push((sac_tensors(&out, budget), progress(&out)));
        std::fs::remove_dir_all(&out).ok();
    }
    let sac = sac_tensors(&sac_out, budget);
    assert!(sac.iter().any(|(k, _)| k.starts_with("actor/")));
    assert!(sac.iter().any(|(k, _)| k.starts_with("q_opt/")));
    assert_eq!(tensors[0].0, sac, "real_ratio = 1 trains SAC's weights");
    assert_eq!(tensors[0].1, progress(&sac_out));
    // The control: with model rows in the batches the same seed gives other weights.
    assert_ne!(tensors[1].0, sac);
    std::fs::remove_dir_all(&sac_out).ok();
}

#[test]
fn a_short_mbpo_run_fits_rolls_out_and_evaluates() {
    nn::threads::set_threads(1);
    let out = scratch("mbpo-ring");
    let c = config(&[
        "run.steps=1500",
        "run.eval_every=500",
        "run.checkpoint_every=1500",
        "run.log_every=100",
        "mbpo.epoch_length=250",
        "mbpo.rollout_schedule=[1, 3, 1, 3]",
    ]);
    train(c, &out, false, 1500);
    let curve = progress(&out);
    println!("evaluation progress {curve:?}");
    assert_eq!(curve.len(), 3);
    let m = metrics(&out);
    let col = |key: &str| -> Vec<f64> {
        m.iter()
            .filter_map(|r| r["learner"].get(key).and_then(|v| v.as_f64()))
            .collect()
    };
    let (k, buffer, mse) = (
        col("rollout_length"),
        col("model_buffer"),
        col("model_holdout_mse"),
    );
    println!("k {k:?}, model buffer {buffer:?}, holdout MSE {mse:?}");
    assert!(mse.iter().all(|v| v.is_finite() && *v > 0.0) && mse.len() >= 4);
    // k grows 1 → 3 with the epochs (250 agent steps each), and the buffer only grows.
    assert_eq!((k[0], k[k.len() - 1]), (1.0, 3.0));
    assert!(k.windows(2).all(|w| w[0] <= w[1]));
    assert!(buffer.windows(2).all(|w| w[0] <= w[1]), "{buffer:?}");
    assert!(
        buffer[buffer.len() - 1] > 2.0 * 100.0,
        "more than 2 fits' rollouts of k = 1 kept"
    );
    assert!(col("q_loss").iter().all(|v| v.is_finite()));
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_resumed_mbpo_run_ends_exactly_as_an_uninterrupted_one() {
    nn::threads::set_threads(1);
    let sets = [
        "run.steps=1200",
        "run.eval_every=600",
        "run.checkpoint_every=600",
        "run.log_every=200",
        "mbpo.epoch_length=300",
        "mbpo.rollout_schedule=[0, 2, 1, 2]",
    ];
    let files = [
        "replay.bin",
        "learner.json",
        "experience.json",
        "model_buffer.bin",
        "mbpo.json",
    ];
    let m = assert_resume_is_exact("mbpo", || config(&sets), 1200, &files);
    assert!(m
        .iter()
        .any(|r| r["learner"].get("model_holdout_mse").is_some()));
}

#[test]
fn an_exported_mbpo_policy_drives_exactly_as_its_checkpoint() {
    let out = scratch("mbpo-export");
    train(config(&["run.checkpoint_every=400"]), &out, false, 400);
    common::assert_export_drives_as_checkpoint(&out);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_mbpo_settings_are_named() {
    let err = |set: &str| {
        MfConfig::load("mbpo", &[set.to_string()])
            .unwrap_err()
            .to_string()
    };
    assert!(err("mbpo.real_ratio=1.5").contains("mbpo.real_ratio"));
    assert!(err("mbpo.rollout_schedule=[5, 5, 1, 1]").contains("mbpo.rollout_schedule"));
    assert!(err("mbpo.model.elites=9").contains("mbpo.model.elites"));
    assert!(err("obs.normalize=true").contains("obs.normalize"));
    assert!(err("mbpo.crash_range=0").contains("mbpo.crash_range"));
}
