//! One checkpoint layout for every learner.
//!
//! ```text
//! <run>/checkpoints/step-0000030000/   the checkpoint after 30,000 agent steps
//!     config.toml                      the run's resolved configuration
//!     state.json                       the run's counters and generators (the learner's type)
//!     weights.safetensors              parameters and optimiser moments (`Learner`)
//!     ...                              what else the learner keeps (a replay)
//! ```
//!
//! A checkpoint is written under `.step-….tmp/` and renamed when complete, so a run killed
//! mid-write leaves the previous one. `--resume` continues from the newest one that loads
//! ([`resume_point`]): a newer one that does not is moved aside to `rejected-step-…` with a
//! warning naming its problem. An exported policy is a folder with `config.toml` and
//! `weights.safetensors` (acting weights only) and no `state.json`.
//!
//! Runs written before this layout stay readable: `step-N` folders without zero padding and
//! model-free runs' `run.json` in place of `state.json`.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::RunError;

/// The checkpoints' folder inside a run directory, and the resolved configuration's file name
/// (the run directory's own names).
pub use eval::run_dir::{CHECKPOINTS, CONFIG};
/// The run's state; a `step-*` folder holding it is complete.
pub const STATE: &str = "state.json";
/// The state file of model-free runs written before the shared layout.
pub const LEGACY_STATE: &str = "run.json";
/// Parameters and optimiser moments.
pub const WEIGHTS: &str = "weights.safetensors";
/// The folder of the exported policy inside a run directory.
pub const POLICY: &str = "policy";
/// The name prefix of a checkpoint that resume set aside.
pub const REJECTED: &str = "rejected-";

/// The folder of the checkpoint after `step` agent steps in `dir`.
pub fn folder(dir: &Path, step: u64) -> PathBuf {
    dir.join(format!("step-{step:010}"))
}

/// The state file of checkpoint `ckpt`: `state.json`, or `run.json` in an older model-free run.
pub fn state_path(ckpt: &Path) -> PathBuf {
    let legacy = ckpt.join(LEGACY_STATE);
    if !ckpt.join(STATE).exists() && legacy.exists() {
        legacy
    } else {
        ckpt.join(STATE)
    }
}

/// The agent step of a `step-N` folder name.
pub fn step_of(path: &Path) -> Option<u64> {
    path.file_name()?
        .to_str()?
        .strip_prefix("step-")?
        .parse()
        .ok()
}

/// The complete checkpoints in `dir`, oldest first, with their steps.
///
/// # Errors
/// [`RunError::Io`] when `dir` exists but cannot be read.
pub fn list(dir: &Path) -> Result<Vec<(u64, PathBuf)>, RunError> {
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(RunError::io(dir))? {
        let path = entry.map_err(RunError::io(dir))?.path();
        if let Some(step) = step_of(&path) {
            if state_path(&path).exists() {
                found.push((step, path));
            }
        }
    }
    found.sort();
    Ok(found)
}

/// Writes a checkpoint at `step` into `dir`: `write` puts the learner's files into the
/// temporary folder, then `config.toml` and `state.json` follow, the folder is renamed to
/// `step-…`, and all but the newest `keep` checkpoints are deleted. Returns its folder.
///
/// # Errors
/// [`RunError::Io`] naming the folder, or `write`'s error.
pub fn commit<E: From<RunError>>(
    dir: &Path,
    step: u64,
    keep: usize,
    config_toml: &str,
    state: &impl Serialize,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<PathBuf, E> {
    let done = folder(dir, step);
    let name = done.file_name().expect("a step folder").to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(RunError::io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(RunError::io(&tmp))?;
    write(&tmp)?;
    nn::checkpoint::write_atomic(&tmp.join(CONFIG), config_toml.as_bytes())
        .map_err(RunError::from)?;
    save_json(&tmp, STATE, state)?;
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(RunError::io(&done))?;
    }
    std::fs::rename(&tmp, &done).map_err(RunError::io(&done))?;
    let all = list(dir)?;
    for (_, old) in all.iter().take(all.len().saturating_sub(keep)) {
        std::fs::remove_dir_all(old).map_err(RunError::io(old))?;
    }
    Ok(done)
}

/// Whether `path` can be acted from: a checkpoint or an exported policy (a `config.toml` and
/// the weights).
pub fn is_loadable(path: &Path) -> bool {
    path.join(CONFIG).exists() && path.join(WEIGHTS).exists()
}

/// The folder that `path` names: a checkpoint or an exported policy itself, a run directory (its
/// newest checkpoint, else its `policy/`) or a run's `checkpoints/`.
///
/// # Errors
/// [`RunError::Checkpoint`] naming the path when none of them holds one.
pub fn resolve(path: &Path) -> Result<PathBuf, RunError> {
    if is_loadable(path) {
        return Ok(path.to_path_buf());
    }
    for dir in [path.join(CHECKPOINTS), path.to_path_buf()] {
        if let Some((_, newest)) = list(&dir)?.pop() {
            return Ok(newest);
        }
    }
    if is_loadable(&path.join(POLICY)) {
        return Ok(path.join(POLICY));
    }
    Err(RunError::Checkpoint(format!(
        "no checkpoint at {} (expected a step-* folder with {STATE} and {WEIGHTS}, an exported \
         policy, or a run directory holding {CHECKPOINTS}/ or {POLICY}/)",
        path.display()
    )))
}

/// A checkpoint that resume passed over, and why.
#[derive(Debug)]
pub struct Rejected<E> {
    /// The checkpoint folder.
    pub path: PathBuf,
    /// What is wrong with it (the error naming the file).
    pub error: E,
}

/// The newest checkpoint in `dir` that `load` reads completely, its folder, and the newer ones
/// passed over, newest first. Nothing is moved.
///
/// # Errors
/// [`RunError::Checkpoint`] (as `E`) when there is no checkpoint, or none loads (each one's
/// problem named).
pub fn newest_good<T, E>(
    dir: &Path,
    mut load: impl FnMut(&Path) -> Result<T, E>,
) -> Result<(T, PathBuf, Vec<Rejected<E>>), E>
where
    E: From<RunError> + std::fmt::Display,
{
    let all = list(dir)?;
    if all.is_empty() {
        return Err(resolve(dir).expect_err("no checkpoint to resolve").into());
    }
    let mut rejected = Vec::new();
    for (_, ckpt) in all.into_iter().rev() {
        match load(&ckpt) {
            Ok(t) => return Ok((t, ckpt, rejected)),
            Err(error) => rejected.push(Rejected { path: ckpt, error }),
        }
    }
    let reasons: Vec<String> = rejected
        .iter()
        .map(|r| format!("{}: {}", r.path.display(), r.error))
        .collect();
    Err(RunError::Checkpoint(format!(
        "no checkpoint in {} loads: {}",
        dir.display(),
        reasons.join("; ")
    ))
    .into())
}

/// What `--resume` continues from: [`newest_good`], with each checkpoint passed over moved aside
/// to `rejected-step-…` (kept for inspection, and out of the way of the checkpoint the resumed
/// run writes at the same step) and a warning on stderr naming it and why.
///
/// # Errors
/// As [`newest_good`]; [`RunError::Io`] when a rejected checkpoint cannot be moved.
pub fn resume_point<T, E>(
    dir: &Path,
    load: impl FnMut(&Path) -> Result<T, E>,
) -> Result<(T, PathBuf), E>
where
    E: From<RunError> + std::fmt::Display,
{
    let (restored, path, rejected) = newest_good(dir, load)?;
    for r in &rejected {
        let aside = set_aside(&r.path)?;
        eprintln!(
            "warning: not resuming from {}: {}; moved it to {} (nothing is deleted)",
            r.path.display(),
            r.error,
            aside.display()
        );
    }
    if !rejected.is_empty() {
        eprintln!("warning: resuming from {}", path.display());
    }
    Ok((restored, path))
}

/// Whether no checkpoint was ever written in `dir`: none there, and none that resume set aside
/// (such a run had checkpoints, and must not silently start over).
///
/// # Errors
/// [`RunError::Io`] when `dir` exists but cannot be read.
pub fn never_written(dir: &Path) -> Result<bool, RunError> {
    let set_aside = std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(REJECTED))
    });
    Ok(list(dir)?.is_empty() && !set_aside)
}

/// Renames checkpoint `path` to a free `rejected-<name>[-k]` beside it.
fn set_aside(path: &Path) -> Result<PathBuf, RunError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let free = (0..)
        .map(|k| {
            let suffix = if k == 0 {
                String::new()
            } else {
                format!("-{k}")
            };
            path.with_file_name(format!("{REJECTED}{name}{suffix}"))
        })
        .find(|p| !p.exists())
        .expect("some name is free");
    std::fs::rename(path, &free).map_err(RunError::io(path))?;
    Ok(free)
}

/// Writes `value` as pretty JSON to `dir/name`, atomically.
///
/// # Errors
/// [`RunError::Nn`] for a failed write.
pub fn save_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> Result<(), RunError> {
    let text = serde_json::to_string_pretty(value).expect("state serialises");
    nn::checkpoint::write_atomic(&dir.join(name), text.as_bytes())?;
    Ok(())
}

/// Reads `path` as JSON.
///
/// # Errors
/// [`RunError::Io`] or [`RunError::Checkpoint`] naming the file.
pub fn load_json<T: DeserializeOwned>(path: &Path) -> Result<T, RunError> {
    let text = std::fs::read_to_string(path).map_err(RunError::io(path))?;
    serde_json::from_str(&text)
        .map_err(|e| RunError::Checkpoint(format!("{}: {e}", path.display())))
}

/// Reads the state of checkpoint `ckpt` ([`state_path`]).
///
/// # Errors
/// As [`load_json`].
pub fn load_state<T: DeserializeOwned>(ckpt: &Path) -> Result<T, RunError> {
    load_json(&state_path(ckpt))
}

#[cfg(test)]
#[path = "checkpoint_tests.rs"]
mod tests;
