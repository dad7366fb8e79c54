//! A PILCO checkpoint in the shared layout (`run::checkpoint`):
//!
//! ```text
//! step-0000001200/
//!     config.toml              the run's resolved configuration
//!     state.json               the counters
//!     weights.safetensors      the policy's parameters and the state scaling (f64): what it acts with
//!     transitions.safetensors  every transition and episode start (f64): what it learns from
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::PilcoConfig;
use crate::driver::{rbf_policy, PilcoDriver, ACTION_DIM};
use crate::error::{PilcoRacingError, Result};
use crate::learner::{LearnState, Transition};
use crate::state::{Standardiser, STATE_DIM};
use crate::tensors::{self, Tensors};

/// The transitions' file.
pub const TRANSITIONS: &str = "transitions.safetensors";
/// Values per transition row: x, u, x_next.
const ROW: usize = 2 * STATE_DIM + ACTION_DIM;

/// The counters (`state.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counters {
    /// Learning iterations done.
    pub iterations: u64,
    /// Real episodes driven.
    pub episodes: u64,
    /// Real agent steps.
    pub steps: u64,
}

/// Writes `state` as the checkpoint after its steps into `dir`, keeping the newest `keep`.
///
/// # Errors
/// An I/O error naming the folder.
pub fn save(dir: &Path, keep: usize, config: &PilcoConfig, state: &LearnState) -> Result<PathBuf> {
    let counters = Counters {
        iterations: state.iterations,
        episodes: state.episodes,
        steps: state.steps,
    };
    run::checkpoint::commit(
        dir,
        state.steps,
        keep,
        &config.to_toml(),
        &counters,
        |tmp| {
            let mut weights = Tensors::new();
            if let Some(s) = &state.standardiser {
                weights.insert("state.mean".into(), (vec![STATE_DIM], s.mean.clone()));
                weights.insert("state.std".into(), (vec![STATE_DIM], s.std.clone()));
            }
            if let Some(p) = &state.policy {
                weights.insert("policy".into(), (vec![p.len()], p.clone()));
            }
            tensors::write(&tmp.join(run::checkpoint::WEIGHTS), &weights)?;
            let mut data = Tensors::new();
            let rows: Vec<f64> = state
                .transitions
                .iter()
                .flat_map(|t| t.x.iter().chain(&t.u).chain(&t.x_next).copied())
                .collect();
            data.insert(
                "transitions".into(),
                (vec![state.transitions.len(), ROW], rows),
            );
            let starts = state.starts.iter().flatten().copied().collect();
            data.insert(
                "starts".into(),
                (vec![state.starts.len(), STATE_DIM], starts),
            );
            tensors::write(&tmp.join(TRANSITIONS), &data)
        },
    )
}

/// The acting part of a checkpoint: the policy and the state scaling.
fn read_weights(ckpt: &Path) -> Result<(Option<Standardiser>, Option<Vec<f64>>)> {
    let path = ckpt.join(run::checkpoint::WEIGHTS);
    let mut w = tensors::read(&path)?;
    let standardiser = if w.contains_key("state.mean") {
        let mean = tensors::take(&mut w, &path, "state.mean", None)?;
        let std = tensors::take(&mut w, &path, "state.std", None)?;
        if mean.len() != STATE_DIM || std.len() != STATE_DIM || std.iter().any(|s| *s <= 0.0) {
            return Err(PilcoRacingError::Checkpoint(format!(
                "{}: the state scaling is not {STATE_DIM} means and positive deviations",
                path.display()
            )));
        }
        Some(Standardiser { mean, std })
    } else {
        None
    };
    let policy = if w.contains_key("policy") {
        Some(tensors::take(&mut w, &path, "policy", None)?)
    } else {
        None
    };
    Ok((standardiser, policy))
}

/// Reads the whole learning state of checkpoint `ckpt`.
///
/// # Errors
/// [`PilcoRacingError::Checkpoint`] or an I/O error naming the file and what is wrong.
pub fn load(ckpt: &Path) -> Result<LearnState> {
    let counters: Counters = run::checkpoint::load_state(ckpt)?;
    let (standardiser, policy) = read_weights(ckpt)?;
    let path = ckpt.join(TRANSITIONS);
    let mut data = tensors::read(&path)?;
    let rows = tensors::take(&mut data, &path, "transitions", Some(ROW))?;
    let starts = tensors::take(&mut data, &path, "starts", Some(STATE_DIM))?;
    let transitions = rows
        .chunks_exact(ROW)
        .map(|r| {
            let mut t = Transition {
                x: [0.0; STATE_DIM],
                u: [0.0; ACTION_DIM],
                x_next: [0.0; STATE_DIM],
            };
            t.x.copy_from_slice(&r[..STATE_DIM]);
            t.u.copy_from_slice(&r[STATE_DIM..STATE_DIM + ACTION_DIM]);
            t.x_next.copy_from_slice(&r[STATE_DIM + ACTION_DIM..]);
            t
        })
        .collect();
    let starts = starts
        .chunks_exact(STATE_DIM)
        .map(|s| s.try_into().expect("rows of STATE_DIM"))
        .collect();
    Ok(LearnState {
        transitions,
        starts,
        standardiser,
        policy,
        iterations: counters.iterations,
        episodes: counters.episodes,
        steps: counters.steps,
    })
}

/// A checkpoint's policy, ready to drive: the checkpoint `path` names (a run directory, its
/// `checkpoints/`, or a checkpoint folder), its configuration and its driver on `track`.
pub struct LoadedPolicy {
    /// The checkpoint folder.
    pub path: PathBuf,
    /// Its configuration.
    pub config: PilcoConfig,
    /// Its policy.
    pub driver: PilcoDriver,
}

impl LoadedPolicy {
    /// Reads the policy of the checkpoint `path` names, to drive on `track`.
    ///
    /// # Errors
    /// When no checkpoint is there, or it holds no policy yet (written before the first
    /// learning iteration).
    pub fn read(path: &Path, track: std::sync::Arc<racing_sim::Track>) -> Result<Self> {
        let ckpt = run::checkpoint::resolve(path)?;
        let config_path = ckpt.join(run::checkpoint::CONFIG);
        let text =
            std::fs::read_to_string(&config_path).map_err(run::RunError::io(&config_path))?;
        let config = PilcoConfig::from_resolved_toml(&text, &config_path.display().to_string())?;
        let (standardiser, policy) = read_weights(&ckpt)?;
        let (Some(standardiser), Some(policy)) = (standardiser, policy) else {
            return Err(PilcoRacingError::Checkpoint(format!(
                "{} holds no policy yet: it was written before the first learning iteration",
                ckpt.display()
            )));
        };
        let policy = rbf_policy(config.learn.basis_functions, &policy)?;
        let driver = PilcoDriver::new(policy, track, config.state.lookahead_m, standardiser);
        Ok(Self {
            path: ckpt,
            config,
            driver,
        })
    }
}
