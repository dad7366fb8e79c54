//! Checkpoints: everything needed to continue a run exactly where it stopped.
//!
//! A checkpoint is a folder `checkpoints/step-NNNNNNNNNN/` holding `weights.safetensors`
//! (parameters and the three Adams' moments, openable from PyTorch), `replay.bin`, `state.json`
//! (counters and generator positions) and the resolved `config.toml`. It is written under a
//! temporary name and renamed when complete, so a run killed mid-write leaves the previous one.
//! Checkpoints are taken between episodes: the simulator's state is then only the episode
//! counter, from which the next episode's seed follows.

use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::replay::Replay;
use crate::{AgentError, DreamerConfig};

/// Where a run stands.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Agent steps taken (prefill included).
    pub env_steps: u64,
    /// Gradient updates made.
    pub train_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Whether prefill and pretraining are done.
    pub prefilled: bool,
    /// The agent step of the next training round.
    pub next_train: u64,
    /// The agent step at or after which the next evaluation runs.
    pub next_eval: u64,
    /// The agent step at or after which the next checkpoint is taken.
    pub next_checkpoint: u64,
    /// Wall time spent before this process started (s).
    pub wall_s: f64,
    /// Training episodes finished since the last training round.
    #[serde(default)]
    pub round_episodes: EpisodeStats,
}

/// Training episodes finished in a round (exploration noise on): a quick look at what the
/// agent does between evaluations.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// How many ended.
    pub count: u32,
    /// How many ended on a wall hit.
    pub crashes: u32,
    /// Mean length (agent steps).
    pub mean_length: f32,
    /// Mean total reward.
    pub mean_return: f32,
}

impl EpisodeStats {
    /// Counts a finished episode.
    pub fn add(&mut self, ep: &crate::replay::Episode) {
        let n = self.count as f32;
        let ret: f32 = ep.rewards.iter().sum();
        self.mean_length = (self.mean_length * n + ep.len() as f32) / (n + 1.0);
        self.mean_return = (self.mean_return * n + ret) / (n + 1.0);
        self.count += 1;
        self.crashes += u32::from(ep.discounts.last() == Some(&0.0));
    }
}

/// A generator's position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    seed: [u8; 32],
    stream: u64,
    word_pos: String,
}

impl RngState {
    /// The state of `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            // u128 does not fit JSON numbers.
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// A generator at this position.
    ///
    /// # Errors
    /// [`AgentError::Checkpoint`] for a malformed position.
    pub fn restore(&self) -> Result<ChaCha8Rng, AgentError> {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| AgentError::Checkpoint(format!("bad word_pos `{}`", self.word_pos)))?;
        rng.set_word_pos(pos);
        Ok(rng)
    }
}

/// `state.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Counters.
    pub counters: Counters,
    /// The training generator (batches, RSSM and imagination noise).
    pub train_rng: RngState,
    /// The acting generator.
    pub acting_rng: RngState,
}

const WEIGHTS: &str = "weights.safetensors";

/// Writes a checkpoint of `agent`, `replay` and `state` under `dir/step-…`, keeping the newest
/// `keep` checkpoints. Returns its folder.
///
/// # Errors
/// [`AgentError::Io`] or [`AgentError::Nn`] when writing fails.
pub fn save(
    dir: &Path,
    agent: &Agent,
    replay: &Replay,
    state: &TrainState,
    keep: usize,
) -> Result<PathBuf, AgentError> {
    std::fs::create_dir_all(dir).map_err(|e| AgentError::io(dir, e))?;
    let name = format!("step-{:010}", state.counters.env_steps);
    let tmp = dir.join(format!(".{name}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| AgentError::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| AgentError::io(&tmp, e))?;
    nn::checkpoint::save(
        &tmp.join(WEIGHTS),
        &agent.store,
        &[
            ("model_opt", &agent.model_opt),
            ("actor_opt", &agent.actor_opt),
            ("value_opt", &agent.value_opt),
        ],
    )?;
    replay.save(&tmp.join("replay.bin"))?;
    let json = serde_json::to_string_pretty(state).expect("state serialises");
    nn::checkpoint::write_atomic(&tmp.join("state.json"), json.as_bytes())?;
    let toml = agent.config.to_toml();
    nn::checkpoint::write_atomic(&tmp.join("config.toml"), toml.as_bytes())?;
    let done = dir.join(&name);
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(|e| AgentError::io(&done, e))?;
    }
    std::fs::rename(&tmp, &done).map_err(|e| AgentError::io(&done, e))?;
    let all = list(dir)?;
    for old in all.iter().take(all.len().saturating_sub(keep)) {
        std::fs::remove_dir_all(old).map_err(|e| AgentError::io(old, e))?;
    }
    Ok(done)
}

/// Complete checkpoints in `dir`, oldest first.
///
/// # Errors
/// [`AgentError::Io`] when `dir` exists but cannot be read.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, AgentError> {
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| AgentError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("step-"))
                && p.join("state.json").exists()
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Resolves `path` to a checkpoint folder: a checkpoint itself, an exported policy, a run
/// directory (its newest checkpoint, else its exported `policy/`) or a run's `checkpoints/`.
///
/// # Errors
/// [`AgentError::Checkpoint`] naming the path when there is none.
pub fn resolve(path: &Path) -> Result<PathBuf, AgentError> {
    let is_policy = |p: &Path| p.join(WEIGHTS).exists() && p.join("config.toml").exists();
    if path.join("state.json").exists() && path.join(WEIGHTS).exists() || is_policy(path) {
        return Ok(path.to_path_buf());
    }
    for dir in [path.join("checkpoints"), path.to_path_buf()] {
        if let Some(last) = list(&dir)?.pop() {
            return Ok(last);
        }
    }
    if is_policy(&path.join(POLICY)) {
        return Ok(path.join(POLICY));
    }
    Err(AgentError::Checkpoint(format!(
        "no checkpoint at {} (expected a step-* folder with state.json and {WEIGHTS}, an \
         exported policy, or a run directory holding checkpoints/ or policy/)",
        path.display()
    )))
}

/// The folder name of an exported policy inside a run directory.
pub const POLICY: &str = "policy";

/// Writes the policy of checkpoint `ckpt` to `out`: the world model's, actor's and value's
/// weights (no optimiser state, no replay) and the config, enough for `dreamer eval` and
/// `dreamer record`. Returns the bytes of the weights file.
///
/// # Errors
/// [`AgentError::Io`], [`AgentError::Nn`] or [`AgentError::Checkpoint`].
pub fn export_policy(agent: &Agent, ckpt: &Path, out: &Path) -> Result<u64, AgentError> {
    std::fs::create_dir_all(out).map_err(|e| AgentError::io(out, e))?;
    let weights = out.join(WEIGHTS);
    nn::checkpoint::save(&weights, &agent.store, &[])?;
    let toml = agent.config.to_toml();
    nn::checkpoint::write_atomic(&out.join("config.toml"), toml.as_bytes())?;
    let source = serde_json::json!({ "exported_from": ckpt.display().to_string() });
    nn::checkpoint::write_atomic(&out.join("policy.json"), source.to_string().as_bytes())?;
    let len = std::fs::metadata(&weights).map_err(|e| AgentError::io(&weights, e))?;
    Ok(len.len())
}

/// The config saved in a checkpoint.
///
/// # Errors
/// [`AgentError::Io`] or [`AgentError::Config`].
pub fn config(ckpt: &Path) -> Result<DreamerConfig, AgentError> {
    let path = ckpt.join("config.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| AgentError::io(&path, e))?;
    DreamerConfig::from_toml(&text, &path.display().to_string(), &[])
}

/// Loads weights (and, when `with_optimisers`, the Adam moments) into `agent`.
///
/// # Errors
/// [`AgentError::Nn`] for a missing or mismatching tensor.
pub fn load_weights(
    ckpt: &Path,
    agent: &mut Agent,
    with_optimisers: bool,
) -> Result<(), AgentError> {
    let path = ckpt.join(WEIGHTS);
    let Agent {
        store,
        model_opt,
        actor_opt,
        value_opt,
        ..
    } = agent;
    if with_optimisers {
        nn::checkpoint::load(
            &path,
            store,
            &mut [
                ("model_opt", model_opt),
                ("actor_opt", actor_opt),
                ("value_opt", value_opt),
            ],
        )?;
    } else {
        nn::checkpoint::load(&path, store, &mut [])?;
    }
    Ok(())
}

/// Reads `state.json` and `replay.bin`.
///
/// # Errors
/// [`AgentError::Io`], [`AgentError::Checkpoint`] or [`AgentError::Replay`].
pub fn load_state(ckpt: &Path) -> Result<(TrainState, Replay), AgentError> {
    let path = ckpt.join("state.json");
    let text = std::fs::read_to_string(&path).map_err(|e| AgentError::io(&path, e))?;
    let state: TrainState = serde_json::from_str(&text)
        .map_err(|e| AgentError::Checkpoint(format!("{}: {e}", path.display())))?;
    let replay = Replay::load(&ckpt.join("replay.bin"))?;
    Ok((state, replay))
}
