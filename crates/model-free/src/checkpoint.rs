//! Checkpoints in the layout every learner shares ([`run::checkpoint`]): a folder
//! `checkpoints/step-NNNNNNNNNN/` with `config.toml`, `state.json` (the run's counters and
//! observation statistics) and what the learner writes (`weights.safetensors`, `learner.json`,
//! `replay.bin`). Runs written before it (`step-N`, `run.json`) stay readable.
//!
//! An exported policy (`policy/`) holds `config.toml`, the run state, `policy.json` and only the
//! weights its learner acts with ([`Algorithm::acting_groups`]); acting reads only those
//! ([`load_acting`]), so policies exported with their critics still load.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::algorithm::Algorithm;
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

/// Whether the parameter `name` is in one of `groups` ([`Algorithm::acting_groups`]): its first
/// path component is one of them, so that `actor` holds `actor/0/weight` but neither
/// `actor_log_std` nor `target/actor/0/weight`.
pub fn in_groups(groups: &[&str], name: &str) -> bool {
    let first = name.split('/').next().unwrap_or(name);
    groups.contains(&first)
}

/// Reads the [`Algorithm::acting_groups`] of `dir/weights.safetensors` into `algo`; its other
/// parameters keep their initial values. A checkpoint, an exported policy and a policy exported
/// before policies held acting weights only (critics included) all hold them.
///
/// # Errors
/// [`MfError::Nn`] or [`MfError::Checkpoint`] naming the file and the missing or misshapen weight.
pub fn load_acting(dir: &Path, algo: &mut dyn Algorithm) -> Result<(), MfError> {
    let path = dir.join(run::checkpoint::WEIGHTS);
    let groups = algo.acting_groups();
    let store = algo.params_and_optimisers_mut().0;
    nn::checkpoint::load_params_where(&path, store, |n| in_groups(groups, n))
        .map_err(|e| run::learner::weights_error(&path, e))?;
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

/// The file `policy.json` of an exported policy: where it came from, and that it holds acting
/// weights only (a policy without it may hold the critics too; both load).
pub const POLICY_INFO: &str = "policy.json";

/// Writes the policy of `src` to `out`: the weights of its learner's
/// [`Algorithm::acting_groups`] (no critics, target networks, optimiser moments or replay), its
/// `config.toml` and its run state (the observation statistics) unchanged, and
/// [`POLICY_INFO`]. `src` is a checkpoint or an exported policy, so a policy exported with its
/// critics converts to one without; `out` may be `src` itself. Returns the bytes of the weights
/// file.
///
/// # Errors
/// I/O, config or checkpoint errors naming the file.
pub fn export_policy(src: &Path, out: &Path) -> Result<u64, MfError> {
    // Everything is read before anything is written, so that `out` may be `src`.
    let loaded = crate::train::Loaded::read(src)?;
    let ckpt = &loaded.path;
    let read = |path: &Path| std::fs::read(path).map_err(MfError::io(path));
    let config = read(&ckpt.join(run::checkpoint::CONFIG))?;
    let state_path = run::checkpoint::state_path(ckpt);
    let state = read(&state_path)?;
    let origin = exported_from(ckpt);
    std::fs::create_dir_all(out).map_err(MfError::io(out))?;
    let weights = out.join(run::checkpoint::WEIGHTS);
    let groups = loaded.algo.acting_groups();
    nn::checkpoint::save_params_where(&weights, loaded.algo.params(), |n| in_groups(groups, n))?;
    nn::checkpoint::write_atomic(&out.join(run::checkpoint::CONFIG), &config)?;
    // `run.json` in a policy of the layout before `state.json` keeps its name.
    let state_name = state_path.file_name().unwrap_or_default();
    nn::checkpoint::write_atomic(&out.join(state_name), &state)?;
    let info = serde_json::json!({ "exported_from": origin, "weights": "acting" });
    nn::checkpoint::write_atomic(&out.join(POLICY_INFO), info.to_string().as_bytes())?;
    Ok(std::fs::metadata(&weights)
        .map_err(MfError::io(&weights))?
        .len())
}

/// The checkpoint a policy came from: the one its [`POLICY_INFO`] names when `ckpt` is itself an
/// exported policy, else `ckpt`.
fn exported_from(ckpt: &Path) -> String {
    std::fs::read_to_string(ckpt.join(POLICY_INFO))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("exported_from")?.as_str().map(String::from))
        .unwrap_or_else(|| ckpt.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_group_is_the_first_component_of_a_name() {
        let groups = ["actor", "actor_log_std"];
        for name in ["actor/0/weight", "actor_log_std", "actor/2/bias"] {
            assert!(in_groups(&groups, name), "{name}");
        }
        for name in [
            "critic/0/weight",
            "target/actor/0/weight",
            "actors/0",
            "opt/m/actor/0",
        ] {
            assert!(!in_groups(&groups, name), "{name}");
        }
        assert!(!in_groups(&["actor"], "actor_log_std"));
    }
}
