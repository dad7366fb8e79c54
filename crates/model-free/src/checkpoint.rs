//! Checkpoints in the layout every learner shares ([`run::checkpoint`]): a folder
//! `checkpoints/step-NNNNNNNNNN/` with `config.toml`, `state.json` (the run's counters and
//! observation statistics) and what the learner writes (`weights.safetensors`, `learner.json`,
//! `replay.bin`). Runs written before it (`step-N`, `run.json`) stay readable.

use std::path::{Path, PathBuf};

use nn::ParamStore;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::obs::RunningNorm;
use crate::MfError;

/// The run's own state in `state.json`.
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
    Ok(run::checkpoint::save_json(dir, name, value)?)
}

/// Reads `dir/name` as JSON.
///
/// # Errors
/// [`MfError::Io`] or [`MfError::Checkpoint`] naming the file.
pub fn load_json<T: DeserializeOwned>(dir: &Path, name: &str) -> Result<T, MfError> {
    Ok(run::checkpoint::load_json(&dir.join(name))?)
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

/// The complete checkpoints in `checkpoints`, oldest first.
///
/// # Errors
/// [`MfError::Io`] when the folder exists but cannot be read.
pub fn list(checkpoints: &Path) -> Result<Vec<(u64, PathBuf)>, MfError> {
    Ok(run::checkpoint::list(checkpoints)?)
}

/// The checkpoint folder a `--checkpoint` path names: a checkpoint folder or an exported policy
/// itself, or a run directory (its newest checkpoint, else the exported policy in its
/// `policy/`).
///
/// # Errors
/// [`MfError::Checkpoint`] when none of them holds a checkpoint.
pub fn resolve(path: &Path) -> Result<PathBuf, MfError> {
    Ok(run::checkpoint::resolve(path)?)
}

/// The run state of checkpoint or policy `ckpt` (`state.json`, or `run.json` before the shared
/// layout).
///
/// # Errors
/// [`MfError::Io`] or [`MfError::Checkpoint`] naming the file.
pub fn run_state(ckpt: &Path) -> Result<RunState, MfError> {
    Ok(run::checkpoint::load_state(ckpt)?)
}

/// Whether the checkpoint or policy `path` names ([`resolve`]) is a model-free learner's: its
/// config names an `algo` (a Dreamer's has none).
pub fn is_model_free(path: &Path) -> bool {
    resolve(path)
        .ok()
        .and_then(|ckpt| std::fs::read_to_string(ckpt.join("config.toml")).ok())
        .and_then(|text| text.parse::<toml::Table>().ok())
        .is_some_and(|table| table.contains_key("algo"))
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

/// Writes the policy of checkpoint `ckpt` to `out`: its `config.toml`, its run state (as
/// `state.json`) and the weights without optimiser moments, target networks or replay, a folder `model-free eval
/// --checkpoint` accepts (a few MB instead of the replay's hundreds). Returns the bytes of the
/// weights file.
///
/// # Errors
/// I/O or checkpoint errors naming the file.
pub fn export_policy(ckpt: &Path, out: &Path) -> Result<u64, MfError> {
    std::fs::create_dir_all(out).map_err(MfError::io(out))?;
    let (from, to) = (ckpt.join("config.toml"), out.join("config.toml"));
    std::fs::copy(&from, &to).map_err(MfError::io(&from))?;
    let state = run::checkpoint::state_path(ckpt);
    let to = out.join(run::checkpoint::STATE);
    std::fs::copy(&state, &to).map_err(MfError::io(&state))?;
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
