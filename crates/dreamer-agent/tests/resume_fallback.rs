//! A corrupt latest checkpoint does not stop `--resume`: the run continues from the newest
//! checkpoint that loads (`keep_checkpoints` keeps two), the corrupt one is moved aside with its
//! files as they were, and resuming fails, naming every checkpoint and its problem, only when
//! none loads. A malformed `config.toml` of the run is named too.

mod common;

use std::path::{Path, PathBuf};

use dreamer_agent::checkpoint;
use dreamer_agent::train::{Silent, TrainOptions, Trainer};
use dreamer_agent::DreamerConfig;
use eval::RunDir;

fn options(out: &Path, resume: bool) -> TrainOptions {
    let sets = [
        "train.steps=2000".to_string(),
        "schedule.eval_every=100000".into(),
    ];
    TrainOptions {
        config: DreamerConfig::load("debug", &sets).unwrap(),
        track: common::austria(),
        seed: 4,
        out: out.to_path_buf(),
        resume,
        steps: None,
        stop_after: None,
    }
}

/// A run stopped after two checkpoints; returns them, oldest first.
fn run_with_two_checkpoints(out: &Path) -> Vec<PathBuf> {
    let finished = Trainer::new(&options(out, false))
        .unwrap()
        .run(Some(1300), &mut Silent)
        .unwrap();
    assert!(!finished);
    let all = checkpoint::list(&out.join("checkpoints")).unwrap();
    assert_eq!(all.len(), 2, "{all:?}");
    all
}

fn step_of(ckpt: &Path) -> u64 {
    let name = ckpt.file_name().unwrap().to_string_lossy();
    name.trim_start_matches("step-").parse().unwrap()
}

/// Each way of breaking one file of the newest checkpoint.
fn corruptions(ckpt: &Path) -> Vec<(&'static str, Vec<u8>)> {
    let read = |f: &str| std::fs::read(ckpt.join(f)).unwrap();
    let weights = read("weights.safetensors");
    let replay = read("replay.bin");
    vec![
        ("weights.safetensors", weights[..weights.len() / 2].to_vec()),
        ("state.json", b"{\"counters\": ".to_vec()),
        ("replay.bin", replay[..40].to_vec()),
        ("config.toml", b"[train]\nsteps\n".to_vec()),
    ]
}

#[test]
fn a_corrupt_latest_checkpoint_falls_back_to_the_previous_one() {
    let out = common::scratch("dreamer-fallback", "one");
    let [older, newest] = <[PathBuf; 2]>::try_from(run_with_two_checkpoints(&out)).unwrap();
    let run = RunDir::open(&out).unwrap();
    for (file, bad) in corruptions(&newest) {
        let good = std::fs::read(newest.join(file)).unwrap();
        std::fs::write(newest.join(file), &bad).unwrap();
        let (chosen, rejected) = checkpoint::newest_good(&run, common::austria(), 0).unwrap();
        assert_eq!(chosen.path, older, "{file}");
        assert_eq!(rejected.len(), 1, "{file}");
        assert_eq!(rejected[0].path, newest);
        let why = rejected[0].error.to_string();
        assert!(
            why.contains(&newest.join(file).display().to_string()),
            "{file}: {why}"
        );
        std::fs::write(newest.join(file), good).unwrap();
    }

    // Resuming with a truncated weights file: the run goes on from the older checkpoint, and
    // the corrupt one is kept aside exactly as it was.
    let weights = std::fs::read(newest.join("weights.safetensors")).unwrap();
    let cut = &weights[..weights.len() / 2];
    std::fs::write(newest.join("weights.safetensors"), cut).unwrap();
    let mut trainer = Trainer::new(&options(&out, true)).unwrap();
    assert_eq!(trainer.counters.env_steps, step_of(&older));
    assert!(!newest.exists());
    let aside = newest.with_file_name(format!(
        "rejected-{}",
        newest.file_name().unwrap().to_string_lossy()
    ));
    assert_eq!(
        std::fs::read(aside.join("weights.safetensors")).unwrap(),
        cut
    );
    assert!(aside.join("replay.bin").is_file() && aside.join("state.json").is_file());
    assert!(!trainer.run(Some(500), &mut Silent).unwrap());
    // The resumed run wrote its own checkpoint at the step of the corrupt one.
    let now = checkpoint::list(&out.join("checkpoints")).unwrap();
    assert!(now.contains(&newest), "{now:?}");
    assert!(aside.is_dir());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resume_fails_naming_every_checkpoint_only_when_none_loads() {
    let out = common::scratch("dreamer-fallback", "none");
    let all = run_with_two_checkpoints(&out);
    for ckpt in &all {
        std::fs::write(ckpt.join("state.json"), b"").unwrap();
    }
    let e = Trainer::new(&options(&out, true))
        .err()
        .expect("no checkpoint loads");
    let message = e.to_string();
    for ckpt in &all {
        let state = ckpt.join("state.json").display().to_string();
        assert!(message.contains(&state), "{state} not in: {message}");
        // Nothing is moved when there is nothing to resume from.
        assert!(ckpt.is_dir());
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_malformed_run_config_is_named_on_resume() {
    let out = common::scratch("dreamer-fallback", "run-config");
    run_with_two_checkpoints(&out);
    let path = out.join("config.toml");
    std::fs::write(&path, "[train]\nsteps\n").unwrap();
    let e = Trainer::new(&options(&out, true))
        .err()
        .expect("malformed config");
    let message = e.to_string();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(message.contains("expected `=`"), "{message}");
}
