//! A checkpoint is a folder `checkpoints/step-N/`: `config.toml`, `run.json` (the run's
//! counters and observation statistics) and what the learner writes (`weights.safetensors`,
//! `learner.json`, `replay.bin`). It is written as `step-N.partial/` and renamed when complete,
//! so a crash never leaves a half-written `step-N`.

use std::path::{Path, PathBuf};

use nn::optim::Adam;
use nn::ParamStore;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::obs::RunningNorm;
use crate::MfError;

/// The run's own state in `run.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// Agent steps taken.
    pub steps: u64,
    /// Iterations done.
    pub iterations: u64,
    /// Checkpoints written before this one (the resets at checkpoints are seeded with it).
    pub checkpoints: u64,
    /// The observation statistics, when the run standardises its inputs.
    pub norm: Option<RunningNorm>,
}

/// Writes `value` as JSON to `dir/name`.
///
/// # Errors
/// [`MfError::Nn`] for a failed write.
pub fn save_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> Result<(), MfError> {
    let text = serde_json::to_string_pretty(value).expect("state serialises");
    nn::checkpoint::write_atomic(&dir.join(name), text.as_bytes())?;
    Ok(())
}

/// Reads `dir/name` as JSON.
///
/// # Errors
/// [`MfError::Io`] or [`MfError::Checkpoint`] naming the file.
pub fn load_json<T: DeserializeOwned>(dir: &Path, name: &str) -> Result<T, MfError> {
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(MfError::io(&path))?;
    serde_json::from_str(&text).map_err(|e| MfError::Checkpoint(format!("{}: {e}", path.display())))
}

/// Writes the weights and optimisers to `dir/weights.safetensors`.
///
/// # Errors
/// [`MfError::Nn`].
pub fn save_weights(dir: &Path, store: &ParamStore, opts: &[(&str, &Adam)]) -> Result<(), MfError> {
    nn::checkpoint::save(&dir.join("weights.safetensors"), store, opts)?;
    Ok(())
}

/// Reads `dir/weights.safetensors` into `store` and `opts` (no optimisers: weights only).
///
/// # Errors
/// [`MfError::Nn`] naming the file and the missing or misshapen tensor.
pub fn load_weights(
    dir: &Path,
    store: &mut ParamStore,
    opts: &mut [(&str, &mut Adam)],
) -> Result<(), MfError> {
    nn::checkpoint::load(&dir.join("weights.safetensors"), store, opts)?;
    Ok(())
}

/// Reads the weights of `dir/weights.safetensors` into `store` for acting: optimiser state is
/// ignored, and a target network missing from the file (an exported policy leaves them out) is
/// set to its online network.
///
/// # Errors
/// [`MfError::Checkpoint`] naming the file and the missing or misshapen weight.
pub fn load_policy_weights(dir: &Path, store: &mut ParamStore) -> Result<(), MfError> {
    let path = dir.join("weights.safetensors");
    let tensors = nn::checkpoint::load_tensors(&path)?;
    for id in store.ids() {
        let name = store.name(id).to_string();
        let t = tensors
            .get(&name)
            .or_else(|| name.strip_prefix("target/").and_then(|n| tensors.get(n)))
            .ok_or_else(|| {
                MfError::Checkpoint(format!("{}: no weight `{name}`", path.display()))
            })?;
        if t.dims() != store.get(id).dims() {
            return Err(MfError::Checkpoint(format!(
                "{}: `{name}` has shape {:?}, the config's network {:?}",
                path.display(),
                t.dims(),
                store.get(id).dims()
            )));
        }
        store.set(id, t.clone());
    }
    Ok(())
}

/// The folder of the checkpoint at `step` in `checkpoints`.
pub fn folder(checkpoints: &Path, step: u64) -> PathBuf {
    checkpoints.join(format!("step-{step}"))
}

/// The complete checkpoints in `checkpoints`, oldest first.
///
/// # Errors
/// [`MfError::Io`] when the folder exists but cannot be read.
pub fn list(checkpoints: &Path) -> Result<Vec<(u64, PathBuf)>, MfError> {
    if !checkpoints.exists() {
        return Ok(Vec::new());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(checkpoints).map_err(MfError::io(checkpoints))? {
        let path = entry.map_err(MfError::io(checkpoints))?.path();
        let step = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("step-"))
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(step) = step {
            if path.join("run.json").exists() {
                found.push((step, path));
            }
        }
    }
    found.sort();
    Ok(found)
}

/// Writes a checkpoint through `write` into `step-N.partial/`, renames it to `step-N/`, and
/// deletes all but the newest `keep` checkpoints.
///
/// # Errors
/// I/O errors naming the folder, or `write`'s.
pub fn commit(
    checkpoints: &Path,
    step: u64,
    keep: usize,
    write: impl FnOnce(&Path) -> Result<(), MfError>,
) -> Result<PathBuf, MfError> {
    let done = folder(checkpoints, step);
    let partial = checkpoints.join(format!("step-{step}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(MfError::io(&partial))?;
    }
    std::fs::create_dir_all(&partial).map_err(MfError::io(&partial))?;
    write(&partial)?;
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(MfError::io(&done))?;
    }
    std::fs::rename(&partial, &done).map_err(MfError::io(&done))?;
    let all = list(checkpoints)?;
    for (_, old) in all.iter().take(all.len().saturating_sub(keep)) {
        std::fs::remove_dir_all(old).map_err(MfError::io(old))?;
    }
    Ok(done)
}

/// The checkpoint folder a `--checkpoint` path names: a checkpoint folder itself, or a run
/// directory (its newest checkpoint, else the exported policy in its `policy/`).
///
/// # Errors
/// [`MfError::Checkpoint`] when none of them holds a checkpoint.
pub fn resolve(path: &Path) -> Result<PathBuf, MfError> {
    if path.join("run.json").exists() {
        return Ok(path.to_path_buf());
    }
    if let Some((_, newest)) = list(&path.join("checkpoints"))?.pop() {
        return Ok(newest);
    }
    let policy = path.join("policy");
    if policy.join("run.json").exists() {
        return Ok(policy);
    }
    Err(MfError::Checkpoint(format!(
        "{}: neither a checkpoint folder nor a run directory with checkpoints or a policy/",
        path.display()
    )))
}

/// Whether a checkpoint tensor is optimiser state (`{name}_opt/m/…`, `opt/v/…`) rather than a
/// weight.
fn is_optimiser_state(name: &str) -> bool {
    let mut parts = name.splitn(3, '/');
    matches!(
        (parts.next(), parts.next(), parts.next()),
        (Some(prefix), Some("m" | "v"), Some(_)) if prefix.ends_with("opt")
    )
}

/// Writes the policy of checkpoint `ckpt` to `out`: its `config.toml`, `run.json` and the
/// weights without optimiser moments, target networks or replay, a folder `model-free eval
/// --checkpoint` accepts (a few MB instead of the replay's hundreds). Returns the bytes of the
/// weights file.
///
/// # Errors
/// I/O or checkpoint errors naming the file.
pub fn export_policy(ckpt: &Path, out: &Path) -> Result<u64, MfError> {
    std::fs::create_dir_all(out).map_err(MfError::io(out))?;
    for file in ["config.toml", "run.json"] {
        let (from, to) = (ckpt.join(file), out.join(file));
        std::fs::copy(&from, &to).map_err(MfError::io(&from))?;
    }
    let tensors = nn::checkpoint::load_tensors(&ckpt.join("weights.safetensors"))?;
    let mut store = ParamStore::new();
    for (name, t) in tensors {
        if !is_optimiser_state(&name) && !name.starts_with("target/") {
            store.add(name, t);
        }
    }
    let path = out.join("weights.safetensors");
    nn::checkpoint::save(&path, &store, &[])?;
    Ok(std::fs::metadata(&path).map_err(MfError::io(&path))?.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optimiser_moments_are_told_from_weights() {
        for name in [
            "opt/m/actor/0/weight",
            "q_opt/v/critic/1/0/bias",
            "dual_opt/m/eta",
        ] {
            assert!(is_optimiser_state(name), "{name}");
        }
        for name in [
            "actor/0/weight",
            "target/critic/m/x",
            "actor_log_std",
            "options/m/x",
        ] {
            assert!(!is_optimiser_state(name), "{name}");
        }
    }
}
