//! Bad run files never panic: the config TOML (a preset's text and a resolved config), `--set`
//! overrides, a checkpoint's `state.json`, `config.toml` and `replay.bin` get random bytes and
//! structured mutations of valid files (`fuzz_inputs`, fixed seed). Each input is accepted or
//! refused with an error naming its file (or the override); an accepted config resolves to a
//! `config.toml` that reads back the same; the files are never changed.

use std::path::{Path, PathBuf};

use dreamer_agent::checkpoint::{self, Counters, RngState, TrainState};
use dreamer_agent::replay::{Episode, Replay};
use dreamer_agent::DreamerConfig;
use fuzz_inputs::proptest::prelude::*;
use fuzz_inputs::proptest::sample::select;
use fuzz_inputs::{binary_file, check, text_file, Field, ODD_NUMBERS, WRONG_TYPES};
use racing_sim::Pose;
use rand::SeedableRng;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dreamer-fuzz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An accepted config must survive its own resolved form.
fn round_trips(config: &DreamerConfig) -> Result<bool, String> {
    let back = DreamerConfig::from_resolved_toml(&config.to_toml(), "resolved")
        .map_err(|e| format!("the resolved form of an accepted config fails: {e}"))?;
    if &back != config {
        return Err("the resolved form reads back another config".into());
    }
    Ok(true)
}

fn named(e: impl std::fmt::Display, name: &str) -> Result<bool, String> {
    let message = e.to_string();
    if message.contains(name) {
        Ok(false)
    } else {
        Err(format!("the error does not name {name}: {message}"))
    }
}

#[test]
fn config_toml_never_panics() {
    let preset = dreamer_agent::config::PRESETS[1].1;
    let resolved = DreamerConfig::load("cpu", &[]).unwrap().to_toml();
    let inputs = prop_oneof![text_file(preset), text_file(&resolved)];
    check("config TOML", inputs, |bytes| {
        let text = String::from_utf8_lossy(bytes);
        for result in [
            DreamerConfig::from_toml(&text, "user.toml", &[]),
            DreamerConfig::from_resolved_toml(&text, "user.toml"),
        ] {
            match result {
                Ok(c) => round_trips(&c)?,
                Err(e) => named(e, "user.toml")?,
            };
        }
        Ok(DreamerConfig::from_resolved_toml(&text, "user.toml").is_ok())
    });
}

#[test]
fn set_overrides_never_panic() {
    let keys = select(vec![
        "train.batch",
        "train.steps",
        "train.gamma",
        "train.compute",
        "model.obs",
        "model.motor_range",
        "model.lidar_decoder",
        "rssm.cell",
        "rssm.free_nats",
        "rssm.embed",
        "env.lidar.n_rays",
        "env.vehicle.mass",
        "env.reward",
        "schedule.eval_actions",
        "train",
        "nosuch.key",
        "train..batch",
        "",
    ]);
    let values = prop_oneof![
        select([&ODD_NUMBERS[..], &WRONG_TYPES[..]].concat()).prop_map(String::from),
        select(vec![
            "3",
            "0.5",
            "ls3c",
            "[1, 2]",
            "[\"mean\"]",
            "{ a = 1 }"
        ])
        .prop_map(String::from),
        "[ -~]{0,24}",
    ];
    let inputs = (keys, select(vec!["=", " = ", "", "=="]), values);
    check("--set overrides", inputs, |(key, eq, value)| {
        let set = format!("{key}{eq}{value}");
        match DreamerConfig::load("debug", std::slice::from_ref(&set)) {
            Ok(c) => round_trips(&c),
            Err(e) if e.to_string().contains(set.trim()) || e.to_string().contains("override") => {
                Ok(false)
            }
            Err(e) => Err(format!("the error does not name the override `{set}`: {e}")),
        }
    });
}

/// A valid checkpoint folder's `state.json`, `replay.bin` and `config.toml` (scans of 16 rays,
/// so that the replay's header is a large part of the file).
fn checkpoint_files() -> (String, Vec<u8>, String) {
    let config = DreamerConfig::load("debug", &["env.lidar.n_rays=16".into()]).unwrap();
    let rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let state = TrainState {
        counters: Counters {
            env_steps: 812,
            train_steps: 40,
            episodes: 3,
            prefilled: true,
            next_train: 900,
            next_eval: 1000,
            next_checkpoint: 1200,
            wall_s: 12.5,
            ..Counters::default()
        },
        train_rng: RngState::of(&rng),
        acting_rng: RngState::of(&rng),
    };
    let mut replay = Replay::new(16, config.train.replay_capacity);
    for len in [3, 2] {
        let mut ep = Episode::default();
        for t in 0..len {
            let scan: Vec<f32> = (0..16).map(|i| 0.5 + i as f32 * 0.1).collect();
            ep.push(
                &scan,
                Pose::new(t as f32, 1.0, 0.5),
                [0.2, -0.1],
                0.3,
                t + 1 == len,
            );
        }
        replay.add(ep);
    }
    let mut bytes = Vec::new();
    replay.write(&mut bytes).unwrap();
    (
        serde_json::to_string_pretty(&state).unwrap(),
        bytes,
        config.to_toml(),
    )
}

fn write_checkpoint(dir: &Path, state: &[u8], replay: &[u8], config: &[u8]) {
    std::fs::write(dir.join("state.json"), state).unwrap();
    std::fs::write(dir.join("replay.bin"), replay).unwrap();
    std::fs::write(dir.join("config.toml"), config).unwrap();
}

/// `load_state` on `dir`: state and replay, or an error naming `file`; the files unchanged.
fn load_state_case(dir: &Path, file: &str) -> Result<bool, String> {
    let before: Vec<Vec<u8>> = ["state.json", "replay.bin", "config.toml"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    let verdict = match checkpoint::load_state(dir) {
        Ok(_) => Ok(true),
        Err(e) => named(e, &dir.join(file).display().to_string()),
    };
    let after: Vec<Vec<u8>> = ["state.json", "replay.bin", "config.toml"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    if before != after {
        return Err("a checkpoint file changed".into());
    }
    verdict
}

#[test]
fn the_valid_checkpoint_files_load() {
    let (state, replay, config) = checkpoint_files();
    let dir = scratch("valid");
    write_checkpoint(&dir, state.as_bytes(), &replay, config.as_bytes());
    let (s, r) = checkpoint::load_state(&dir).unwrap();
    assert_eq!((s.counters.env_steps, r.steps(), r.n_rays()), (812, 5, 16));
}

#[test]
fn state_json_never_panics() {
    let (state, replay, config) = checkpoint_files();
    let dir = scratch("state");
    check("checkpoint state.json", text_file(&state), |bytes| {
        write_checkpoint(&dir, bytes, &replay, config.as_bytes());
        load_state_case(&dir, "state.json")
    });
}

#[test]
fn checkpoint_config_never_panics() {
    let (state, replay, config) = checkpoint_files();
    let dir = scratch("config");
    check("checkpoint config.toml", text_file(&config), |bytes| {
        write_checkpoint(&dir, state.as_bytes(), &replay, bytes);
        match checkpoint::config(&dir) {
            Ok(c) => round_trips(&c)?,
            Err(e) => named(e, &dir.join("config.toml").display().to_string())?,
        };
        load_state_case(&dir, "config.toml")
    });
}

#[test]
fn replay_file_never_panics() {
    let (state, replay, config) = checkpoint_files();
    let dir = scratch("replay");
    // The header's n_rays, capacity and episode count, and the first episode's length.
    let fields = [8, 16, 24, 32]
        .map(|offset| Field {
            offset,
            bytes: 8,
            big_endian: false,
        })
        .to_vec();
    check("replay.bin", binary_file(replay, fields), |bytes| {
        write_checkpoint(&dir, state.as_bytes(), bytes, config.as_bytes());
        load_state_case(&dir, "replay.bin")
    });
}
