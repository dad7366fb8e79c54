//! A Dreamer, a SAC and a PPO run write the same checkpoint layout and resume through the same
//! code path (`run::checkpoint::resume_point`): each is stopped after two checkpoints, its newest
//! checkpoint's weights are cut in half, and `--resume` continues from the older one, sets the
//! broken one aside as `rejected-step-…`, and finishes the run.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use racing_sim::Track;
use run::checkpoint::{self, CONFIG, STATE, WEIGHTS};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("run-every-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

/// The run's checkpoints, which must be in the shared layout; cuts the newest one's weights.
fn break_newest(out: &Path) -> (u64, u64) {
    let all = checkpoint::list(&out.join(checkpoint::CHECKPOINTS)).unwrap();
    assert!(all.len() >= 2, "{all:?}");
    for (step, dir) in &all {
        assert_eq!(
            dir.file_name().unwrap().to_string_lossy(),
            format!("step-{step:010}")
        );
        for file in [CONFIG, STATE, WEIGHTS] {
            assert!(dir.join(file).exists(), "{} lacks {file}", dir.display());
        }
    }
    let (newest, dir) = all.last().unwrap();
    let weights = std::fs::read(dir.join(WEIGHTS)).unwrap();
    std::fs::write(dir.join(WEIGHTS), &weights[..weights.len() / 2]).unwrap();
    (all[all.len() - 2].0, *newest)
}

/// After the resume: the broken checkpoint was set aside, not deleted, and the run finished.
fn assert_resumed_past(out: &Path, newest: u64) {
    let ckpts = out.join(checkpoint::CHECKPOINTS);
    assert!(
        ckpts.join(format!("rejected-step-{newest:010}")).exists(),
        "the broken checkpoint was not set aside"
    );
    let invocations = std::fs::read_to_string(out.join(run::invocation::INVOCATIONS)).unwrap();
    let lines: Vec<run::Invocation> = invocations
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert!(!lines[0].resume && lines[1].resume);
}

fn ring() -> Arc<Track> {
    Arc::new(Track::ring(3.8, 6.2, 0.05).expect("ring"))
}

fn model_free_run(name: &str, preset: &str, sets: &[&str], half: u64) {
    nn::threads::set_threads(1);
    let out = scratch(name);
    let mut all = vec!["obs.rays=36".to_string(), "run.threads=1".into()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let config = || model_free::MfConfig::load(preset, &all).unwrap();
    let train = |resume: bool, budget: u64| {
        let mut t = model_free::train::Trainer::new(
            config(),
            ring(),
            ("ring", None),
            0,
            &out,
            resume,
            budget,
        )
        .unwrap();
        t.run(budget, |_| {}).unwrap();
    };
    train(false, 2 * half);
    let (older, newest) = break_newest(&out);
    assert!(older < newest);
    train(true, 3 * half);
    assert_resumed_past(&out, newest);
    // It went on from the older checkpoint past the broken one's step, to its budget.
    let last = checkpoint::list(&out.join(checkpoint::CHECKPOINTS)).unwrap();
    assert!(last.last().unwrap().0 >= 3 * half, "{last:?}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn sac_resumes_past_a_broken_checkpoint() {
    model_free_run(
        "sac",
        "sac",
        &[
            "run.eval_every=100000",
            "run.checkpoint_every=300",
            "run.keep_checkpoints=3",
            "sac.hidden=[16]",
            "sac.batch=16",
            "sac.buffer=1000",
            "sac.learning_starts=100",
        ],
        300,
    );
}

#[test]
fn ppo_resumes_past_a_broken_checkpoint() {
    model_free_run(
        "ppo",
        "ppo",
        &[
            "run.envs=2",
            "run.eval_every=100000",
            "run.checkpoint_every=256",
            "run.keep_checkpoints=3",
            "ppo.rollout=64",
            "ppo.minibatches=4",
            "ppo.epochs=1",
        ],
        256,
    );
}

#[test]
fn dreamer_resumes_past_a_broken_checkpoint() {
    use dreamer_agent::train::{Silent, TrainOptions, Trainer};
    nn::threads::set_threads(1);
    let out = scratch("dreamer");
    let sets = [
        "train.steps=2000".to_string(),
        "schedule.eval_every=100000".into(),
        "schedule.keep_checkpoints=3".into(),
    ];
    let options = |resume: bool| TrainOptions {
        config: dreamer_agent::DreamerConfig::load("debug", &sets).unwrap(),
        track: Arc::new(Track::load("austria").unwrap()),
        seed: 4,
        out: out.clone(),
        resume,
        steps: None,
        stop_after: None,
    };
    let finished = Trainer::new(&options(false))
        .unwrap()
        .run(Some(1300), &mut Silent)
        .unwrap();
    assert!(!finished);
    let (_, newest) = break_newest(&out);
    // The library writes no invocations (the binary does): record both as the binary would.
    run::Invocation::capture("austria", None, 4, false)
        .append(&out)
        .unwrap();
    let finished = Trainer::new(&options(true))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap();
    run::Invocation::capture("austria", None, 4, true)
        .append(&out)
        .unwrap();
    assert!(finished);
    assert_resumed_past(&out, newest);
    std::fs::remove_dir_all(&out).unwrap();
}
