//! Checkpoints: everything needed to continue a run exactly where it stopped, in the layout every
//! learner shares ([`run::checkpoint`]).
//!
//! A Dreamer checkpoint `checkpoints/step-NNNNNNNNNN/` holds `weights.safetensors` (parameters
//! and the three Adams' moments, openable from PyTorch), `replay.bin`, `state.json` (counters
//! and generator positions) and the resolved `config.toml`. Checkpoints are taken between
//! episodes: the simulator's state is then only the episode counter, from which the next
//! episode's seed follows.
//!
//! `--resume` continues from [`resume_point`]: the newest checkpoint that loads completely; a
//! newer one that does not is moved aside to `rejected-step-…` with a warning naming its
//! problem, and resuming fails only when none loads.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use eval::{ActMode, RunDir, Stochastic};
use racing_sim::Track;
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

pub use eval::RngState;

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

use run::checkpoint::WEIGHTS;
use run::Learner;

// The three Adams' moments are saved as `model_opt/…`, `actor_opt/…`, `value_opt/…`.
run::impl_learner!(Agent, store, [model_opt, actor_opt, value_opt]);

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
    run::checkpoint::commit(
        dir,
        state.counters.env_steps,
        keep,
        &agent.config.to_toml(),
        state,
        |tmp| -> Result<(), AgentError> {
            agent.save_weights(tmp)?;
            replay.save(&tmp.join("replay.bin"))
        },
    )
}

/// Complete checkpoints in `dir`, oldest first.
///
/// # Errors
/// [`AgentError::Io`] when `dir` exists but cannot be read.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, AgentError> {
    Ok(run::checkpoint::list(dir)?
        .into_iter()
        .map(|(_, p)| p)
        .collect())
}

/// Resolves `path` to a checkpoint folder: a checkpoint itself, an exported policy, a run
/// directory (its newest checkpoint, else its exported `policy/`) or a run's `checkpoints/`.
///
/// # Errors
/// [`AgentError::Checkpoint`] naming the path when there is none.
pub fn resolve(path: &Path) -> Result<PathBuf, AgentError> {
    Ok(run::checkpoint::resolve(path)?)
}

/// The folder name of an exported policy inside a run directory.
pub const POLICY: &str = run::checkpoint::POLICY;

/// The modules an agent acts with: the observation encoder, the RSSM (posterior filtering) and
/// the actor. The decoders, the reward and continuation heads and the critics only train.
pub const ACTING_MODULES: [&str; 3] = ["encoder/", "rssm/", "actor/"];

/// Whether the parameter `name` belongs to an [`ACTING_MODULES`] module.
pub fn is_acting(name: &str) -> bool {
    ACTING_MODULES.iter().any(|m| name.starts_with(m))
}

/// Writes the policy of checkpoint `ckpt` to `out`: the weights of the [`ACTING_MODULES`] (no
/// decoders, critics, optimiser state or replay) and the config, enough for `dreamer eval`,
/// `dreamer record` and the Python package's `Policy`. Returns the bytes of the weights file.
/// `policy.json` names the checkpoint it came from (the original one, when `ckpt` is itself an
/// exported policy).
///
/// # Errors
/// [`AgentError::Io`], [`AgentError::Nn`] or [`AgentError::Checkpoint`].
pub fn export_policy(agent: &Agent, ckpt: &Path, out: &Path) -> Result<u64, AgentError> {
    let origin = std::fs::read_to_string(ckpt.join("policy.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v.get("exported_from")
                .and_then(|f| f.as_str())
                .map(String::from)
        })
        .unwrap_or_else(|| ckpt.display().to_string());
    std::fs::create_dir_all(out).map_err(|e| AgentError::io(out, e))?;
    let weights = out.join(WEIGHTS);
    nn::checkpoint::save_params_where(&weights, &agent.store, is_acting)?;
    let toml = agent.config.to_toml();
    nn::checkpoint::write_atomic(&out.join("config.toml"), toml.as_bytes())?;
    let source = serde_json::json!({ "exported_from": origin, "weights": "acting" });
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
    DreamerConfig::from_resolved_toml(&text, &path.display().to_string())
}

/// Loads weights (and, when `with_optimisers`, the Adam moments) into `agent`.
///
/// # Errors
/// [`AgentError::Nn`] for an unreadable file or a missing tensor, [`AgentError::Checkpoint`]
/// naming the file for a tensor of another shape than the agent's.
pub fn load_weights(
    ckpt: &Path,
    agent: &mut Agent,
    with_optimisers: bool,
) -> Result<(), AgentError> {
    Ok(agent.load_weights(ckpt, with_optimisers)?)
}

/// The agent of the checkpoint or exported policy that `path` names ([`resolve`]), with the
/// weights of its [`ACTING_MODULES`] (the others stay as initialised), acting in
/// [`ActMode::Mode`] (no exploration), and the folder it was read from:
/// what `dreamer eval`, `dreamer record` and the Python package's `Policy` run.
///
/// `track` only sizes the observation codec's training targets (the occupancy map); acting
/// reads the scan alone, so any track will do for a policy driven elsewhere.
///
/// # Errors
/// [`AgentError::Checkpoint`], [`AgentError::Config`], [`AgentError::Io`] or
/// [`AgentError::Nn`], naming the file.
pub fn load_for_acting(path: &Path, track: Arc<Track>) -> Result<(Agent, PathBuf), AgentError> {
    let ckpt = resolve(path)?;
    let config = config(&ckpt)?;
    let mut agent = Agent::new(&config, track, 0)?;
    let path = ckpt.join(WEIGHTS);
    nn::checkpoint::load_params_where(&path, &mut agent.store, is_acting)
        .map_err(|e| AgentError::from(run::learner::weights_error(&path, e)))?;
    agent.set_act_mode(ActMode::Mode);
    Ok((agent, ckpt))
}

/// Reads `state.json` and `replay.bin`, checking the replay against the checkpoint's
/// `config.toml` (a replay of other scans than the config's LiDAR would be cut at the wrong
/// places when sampled).
///
/// # Errors
/// [`AgentError::Io`], [`AgentError::Config`], [`AgentError::Checkpoint`] or
/// [`AgentError::Replay`], each naming the file.
pub fn load_state(ckpt: &Path) -> Result<(TrainState, Replay), AgentError> {
    let path = ckpt.join(run::checkpoint::STATE);
    let state: TrainState = run::checkpoint::load_json(&path)?;
    for rng in [&state.train_rng, &state.acting_rng] {
        rng.restore()
            .map_err(|e| AgentError::Checkpoint(format!("{}: {e}", path.display())))?;
    }
    let config = config(ckpt)?;
    let replay_path = ckpt.join("replay.bin");
    let replay = Replay::load(&replay_path)?;
    let (n_rays, capacity) = (config.env.lidar.n_rays, config.train.replay_capacity);
    if replay.n_rays() != n_rays || replay.capacity() != capacity {
        return Err(AgentError::Replay(format!(
            "{}: holds scans of {} rays and a capacity of {} steps, but {} says \
             env.lidar.n_rays = {n_rays} and train.replay_capacity = {capacity}",
            replay_path.display(),
            replay.n_rays(),
            replay.capacity(),
            ckpt.join("config.toml").display()
        )));
    }
    Ok((state, replay))
}

/// A checkpoint that `--resume` passed over, and why.
pub type Rejected = run::checkpoint::Rejected<AgentError>;

/// A checkpoint read back completely: what `--resume` continues from.
pub struct Restored {
    /// The checkpoint folder.
    pub path: PathBuf,
    /// Its config.
    pub config: DreamerConfig,
    /// An agent for the track with the checkpoint's weights and Adam moments (its acting
    /// generator is restored from `state` by the caller).
    pub agent: Agent,
    /// Counters and generator positions.
    pub state: TrainState,
    /// The replay.
    pub replay: Replay,
}

/// The newest checkpoint of `run` that loads completely (config, weights and Adam moments into
/// an agent built for `track` from `seed`, state and replay), loaded, and the newer ones passed
/// over, newest first. Nothing is removed: a rejected checkpoint stays on disk for inspection.
///
/// # Errors
/// [`AgentError::Checkpoint`] when the run has no checkpoint, or none that loads (each one's
/// problem named); [`AgentError::Config`] naming the run's `config.toml` when it is malformed.
pub fn newest_good(
    run: &RunDir,
    track: Arc<Track>,
    seed: u64,
) -> Result<(Restored, Vec<Rejected>), AgentError> {
    check_run_config(run)?;
    let (restored, _, rejected) = run::checkpoint::newest_good(&run.checkpoints_dir(), |ckpt| {
        load_checked(ckpt, track.clone(), seed)
    })?;
    Ok((restored, rejected))
}

/// The checkpoint `--resume` continues from: [`newest_good`], with each checkpoint passed over
/// moved aside to `rejected-step-…` in the same folder (kept for inspection, and out of the way
/// of the checkpoint the resumed run writes at the same step) and a warning on stderr naming it
/// and why.
///
/// # Errors
/// As [`newest_good`]; [`AgentError::Io`] when a rejected checkpoint cannot be moved.
pub fn resume_point(run: &RunDir, track: Arc<Track>, seed: u64) -> Result<Restored, AgentError> {
    check_run_config(run)?;
    let (restored, _) = run::checkpoint::resume_point(&run.checkpoints_dir(), |ckpt| {
        load_checked(ckpt, track.clone(), seed)
    })?;
    Ok(restored)
}

/// Whether `run` has never written a checkpoint: none in `checkpoints/`, and none that resume
/// set aside as corrupt (such a run had checkpoints, and must not silently start over).
///
/// # Errors
/// [`AgentError::Io`] when `checkpoints/` exists but cannot be read.
pub fn never_written(run: &RunDir) -> Result<bool, AgentError> {
    Ok(run::checkpoint::never_written(&run.checkpoints_dir())?)
}

/// Refuses a malformed `config.toml` of the run, naming it: a run whose own config does not
/// read is not resumed from a checkpoint's copy without a word.
fn check_run_config(run: &RunDir) -> Result<(), AgentError> {
    let run_config = run.config_path();
    let text = std::fs::read_to_string(&run_config).map_err(|e| AgentError::io(&run_config, e))?;
    DreamerConfig::from_resolved_toml(&text, &run_config.display().to_string()).map_err(|e| {
        AgentError::Config(format!(
            "{} (every checkpoint holds a copy of the run's config as config.toml)",
            strip_config_prefix(e)
        ))
    })?;
    Ok(())
}

/// Loads checkpoint `ckpt` completely, refusing one whose weights are not finite.
fn load_checked(ckpt: &Path, track: Arc<Track>, seed: u64) -> Result<Restored, AgentError> {
    let config = config(ckpt)?;
    let mut agent = Agent::new(&config, track, seed)?;
    agent.load_weights(ckpt, true)?;
    if let Some(name) = agent.non_finite_param() {
        return Err(AgentError::Checkpoint(format!(
            "{}: parameter `{name}` holds a NaN or infinity",
            ckpt.join(WEIGHTS).display(),
        )));
    }
    let (state, replay) = load_state(ckpt)?;
    Ok(Restored {
        path: ckpt.to_path_buf(),
        config,
        agent,
        state,
        replay,
    })
}

fn strip_config_prefix(e: AgentError) -> String {
    match e {
        AgentError::Config(m) => m,
        other => other.to_string(),
    }
}
