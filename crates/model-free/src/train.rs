//! The run loop shared by every learner: iterations of the learner, `metrics.jsonl` lines,
//! evaluations with the paper's protocol, checkpoints, and resuming exactly where a run stopped.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use eval::{EvalProtocol, EvalRecord, Evaluation, RunDir};
use racing_sim::{RacingEnv, Track};
use run::Invocation;
use serde::{Deserialize, Serialize};

use crate::algorithm::{build, mean_metrics, Algorithm, Metrics};
use crate::checkpoint::{self, RunState};
use crate::collect::{Collector, EpisodeStats};
use crate::config::MfConfig;
use crate::driver::Driver;
use crate::MfError;

/// One line of `metrics.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRecord {
    /// Agent steps, summed over the environments.
    pub step: u64,
    /// Iterations of the learner so far.
    pub iteration: u64,
    /// Training episodes finished since the previous line.
    pub episodes: EpisodeStats,
    /// The learner's metrics, averaged over the iterations since the previous line.
    pub learner: Metrics,
    /// Seconds since this process started training (not reproducible, unlike the rest).
    pub wall_s: f64,
}

/// What [`Trainer::run`] reports after each iteration.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Agent steps so far.
    pub steps: u64,
    /// The budget.
    pub budget: u64,
    /// Mean progress of the latest evaluation.
    pub last_eval: Option<f64>,
    /// Agent steps per second in this process.
    pub steps_per_s: f64,
}

/// A training run.
pub struct Trainer {
    config: MfConfig,
    run: RunDir,
    track: Arc<Track>,
    seed: u64,
    collector: Collector,
    algo: Box<dyn Algorithm>,
    eval_env: RacingEnv,
    protocol: EvalProtocol,
    state: RunState,
    pending: Vec<Metrics>,
    /// Step and mean progress of the newest evaluation in `eval.jsonl`.
    last_eval: Option<(u64, f64)>,
    /// Step of the newest checkpoint.
    last_checkpoint: Option<u64>,
}

/// The seed of the episode starts after `checkpoints` checkpoints.
fn reset_seed(seed: u64, checkpoints: u64) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(checkpoints.wrapping_mul(0x1000_0000_01B3))
}

/// Whether a schedule of period `every` fires between `before` and `now` agent steps.
fn crossed(before: u64, now: u64, every: u64) -> bool {
    now / every > before / every
}

impl Trainer {
    /// Starts a run in `out` on `track` (given as `track_spec` and `--start`, for
    /// `invocations.jsonl`), or with `resume` continues it from its newest checkpoint that loads
    /// (then `config` must be the run's own, as `MfConfig::load` reads it from
    /// `out/config.toml`).
    ///
    /// # Errors
    /// [`MfError::Checkpoint`] when starting over a run that has records (without `resume`), or
    /// resuming one without checkpoints; the run directory's, simulator's and learner's errors.
    pub fn new(
        config: MfConfig,
        track: Arc<Track>,
        (track_spec, start): (&str, Option<&str>),
        seed: u64,
        out: &Path,
        resume: bool,
        budget: u64,
    ) -> Result<Self, MfError> {
        // Everything that can refuse the config comes before the run directory is written.
        let mut collector = Collector::new(&config, track.clone())?;
        let mut algo = build(&config, collector.dim(), seed)?;
        let run = RunDir::create(out, &config.to_toml())?;
        let checkpoints = checkpoint::list(&run.checkpoints_dir())?;
        let has_records = run.eval_path().exists() || run.metrics_path().exists();
        if !resume && (has_records || !checkpoints.is_empty()) {
            return Err(MfError::Checkpoint(format!(
                "{} already holds a run; pass --resume to continue it or choose a new --out",
                out.display()
            )));
        }
        let mut state = RunState {
            steps: 0,
            iterations: 0,
            checkpoints: 0,
            norm: collector.norm().cloned(),
        };
        let resumed_from = if resume && !checkpoints.is_empty() {
            // The newest checkpoint that loads completely; newer ones are set aside, named.
            let ((loaded, loaded_state), dir) =
                run::checkpoint::resume_point(&run.checkpoints_dir(), |dir| {
                    load_checked(&config, collector.dim(), seed, dir)
                })?;
            let step = run::checkpoint::step_of(&dir).unwrap_or(loaded_state.steps);
            (algo, state) = (loaded, loaded_state);
            collector.restore(state.steps, state.norm.clone());
            truncate_after(&run.metrics_path(), step)?;
            truncate_after(&run.eval_path(), step)?;
            Some(step)
        } else if resume && has_records {
            return Err(MfError::Checkpoint(format!(
                "{} has records but no checkpoint to resume from; start it over in a new --out",
                out.display()
            )));
        } else {
            None
        };
        // Every run, fresh or resumed, starts its episodes here as a checkpoint does.
        collector.reset(reset_seed(seed, state.checkpoints))?;
        algo.on_reset();
        let mut invocation = Invocation::capture(track_spec, start, seed, resume);
        (invocation.budget, invocation.resumed_from) = (Some(budget), resumed_from);
        invocation.append(run.path())?;
        let protocol = EvalProtocol {
            episodes: config.run.eval_episodes,
            ..EvalProtocol::default()
        };
        let eval_env = protocol.env(track.clone(), &config.env)?;
        let last_eval = run
            .eval_curve()?
            .last()
            .map(|p| (p.step, f64::from(p.progress)));
        let last_checkpoint = checkpoints.last().map(|c| c.0);
        Ok(Self {
            config,
            run,
            track,
            seed,
            collector,
            algo,
            eval_env,
            protocol,
            state,
            pending: Vec::new(),
            last_eval,
            last_checkpoint,
        })
    }

    /// The run directory.
    pub fn run_dir(&self) -> &RunDir {
        &self.run
    }

    /// Trains until `budget` agent steps, evaluating every `run.eval_every` and at the end,
    /// checkpointing every `run.checkpoint_every` and at the end, and marks the run done.
    ///
    /// # Errors
    /// The learner's, the simulator's and the run directory's errors; a diverged learner leaves
    /// the last checkpoint in place.
    pub fn run(
        &mut self,
        budget: u64,
        mut on_progress: impl FnMut(&Progress),
    ) -> Result<(), MfError> {
        let start = Instant::now();
        let start_steps = self.state.steps;
        let r = self.config.run.clone();
        while self.state.steps < budget {
            let before = self.state.steps;
            let metrics = self.algo.iterate(&mut self.collector)?;
            self.pending.push(metrics);
            self.state.iterations += 1;
            self.state.steps = self.collector.steps();
            let now = self.state.steps;
            let ckpt = crossed(before, now, r.checkpoint_every);
            if crossed(before, now, r.log_every) || ckpt {
                self.log(start)?;
            }
            if crossed(before, now, r.eval_every) {
                self.evaluate()?;
            }
            if ckpt {
                self.checkpoint()?;
            }
            on_progress(&Progress {
                steps: now,
                budget,
                last_eval: self.last_eval.map(|e| e.1),
                steps_per_s: (now - start_steps) as f64 / start.elapsed().as_secs_f64().max(1e-9),
            });
        }
        if !self.pending.is_empty() {
            self.log(start)?;
        }
        if self.last_eval.map(|e| e.0) != Some(self.state.steps) {
            self.evaluate()?;
        }
        if self.last_checkpoint != Some(self.state.steps) {
            self.checkpoint()?;
        }
        self.run.mark_done(&format!(
            "{} agent steps, last evaluation {:.4}",
            self.state.steps,
            self.last_eval.map_or(f64::NAN, |e| e.1)
        ))?;
        Ok(())
    }

    fn log(&mut self, start: Instant) -> Result<(), MfError> {
        let record = MetricsRecord {
            step: self.state.steps,
            iteration: self.state.iterations,
            episodes: self.collector.take_episodes(),
            learner: mean_metrics(&std::mem::take(&mut self.pending)),
            wall_s: start.elapsed().as_secs_f64(),
        };
        self.run.append_metrics(&record)?;
        Ok(())
    }

    /// Evaluates the current learner with the paper's protocol and appends it to `eval.jsonl`.
    fn evaluate(&mut self) -> Result<Evaluation, MfError> {
        let evaluation = evaluate(
            &self.protocol,
            &mut self.eval_env,
            &self.config,
            self.algo.as_mut(),
            &self.collector,
        )?;
        self.run
            .append_eval(&EvalRecord::new(self.state.steps, &evaluation))?;
        self.last_eval = Some((self.state.steps, evaluation.aggregate.progress.mean));
        Ok(evaluation)
    }

    fn checkpoint(&mut self) -> Result<(), MfError> {
        self.state.norm = self.collector.norm().cloned();
        // Counted before it is saved: a resumed run must reset with the same seed as this one.
        self.state.checkpoints += 1;
        let algo = &self.algo;
        run::checkpoint::commit(
            &self.run.checkpoints_dir(),
            self.state.steps,
            self.config.run.keep_checkpoints,
            &self.config.to_toml(),
            &self.state,
            |dir| algo.save(dir),
        )?;
        self.last_checkpoint = Some(self.state.steps);
        self.collector
            .reset(reset_seed(self.seed, self.state.checkpoints))?;
        self.algo.on_reset();
        Ok(())
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }
}

/// A learner for `config` with checkpoint `dir` loaded completely (weights, optimisers,
/// replay, generators), and the run state; refuses one whose weights are not finite.
fn load_checked(
    config: &MfConfig,
    dim: usize,
    seed: u64,
    dir: &Path,
) -> Result<(Box<dyn Algorithm>, RunState), MfError> {
    let state = checkpoint::run_state(dir)?;
    let mut algo = build(config, dim, seed)?;
    algo.load(dir)?;
    if let Some(name) = algo.non_finite_param() {
        return Err(MfError::Checkpoint(format!(
            "{}: parameter `{name}` holds a NaN or infinity",
            dir.join(run::checkpoint::WEIGHTS).display()
        )));
    }
    Ok((algo, state))
}

/// Evaluates `algo` with `protocol` in `env` (an evaluation environment), seeing scans as the
/// run's `collector` does.
///
/// # Errors
/// The protocol's errors.
pub fn evaluate(
    protocol: &EvalProtocol,
    env: &mut RacingEnv,
    config: &MfConfig,
    algo: &mut (dyn Algorithm + 'static),
    collector: &Collector,
) -> Result<Evaluation, MfError> {
    let mut driver = Driver::new(
        config.algo.name(),
        algo,
        collector.encoder().clone(),
        collector.norm().cloned(),
        config.action.clone(),
    );
    Ok(protocol.run_in_mode(env, &mut driver)?)
}

/// Drops the lines of a JSON-lines log whose `step` is beyond `step` (what a resumed run will
/// write again).
fn truncate_after(path: &Path, step: u64) -> Result<(), MfError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: String = text
        .lines()
        .filter(|line| {
            serde_json::from_str::<serde_json::Value>(line)
                .ok()
                .and_then(|v| v.get("step").and_then(serde_json::Value::as_u64))
                .is_some_and(|s| s <= step)
        })
        .map(|l| format!("{l}\n"))
        .collect();
    nn::checkpoint::write_atomic(path, kept.as_bytes())?;
    Ok(())
}

/// A trained learner read back from a checkpoint, ready to drive.
pub struct Loaded {
    /// The checkpoint folder.
    pub path: std::path::PathBuf,
    /// Its config.
    pub config: MfConfig,
    /// The learner with the checkpoint's acting weights ([`Algorithm::acting_groups`]; the
    /// critics and target networks stay as initialised: acting never reads them).
    pub algo: Box<dyn Algorithm>,
    /// The observation statistics it was trained with.
    pub norm: Option<crate::obs::RunningNorm>,
    /// Agent steps it was trained for.
    pub steps: u64,
}

impl Loaded {
    /// Reads the checkpoint or exported policy a path names ([`checkpoint::resolve`]) for acting:
    /// its config, run state and acting weights ([`checkpoint::load_acting`]).
    ///
    /// # Errors
    /// [`MfError::Checkpoint`], [`MfError::Config`] or I/O errors naming the file.
    pub fn read(path: &Path) -> Result<Self, MfError> {
        let ckpt = checkpoint::resolve(path)?;
        let config_path = ckpt.join("config.toml");
        let text = std::fs::read_to_string(&config_path).map_err(MfError::io(&config_path))?;
        let config = MfConfig::from_resolved_toml(&text, &config_path.display().to_string())?;
        let state = checkpoint::run_state(&ckpt)?;
        let dim = crate::obs::ObsEncoder::new(&config.env, &config.obs)?.dim();
        let mut algo = build(&config, dim, 0)?;
        checkpoint::load_acting(&ckpt, algo.as_mut())?;
        Ok(Self {
            path: ckpt,
            config,
            algo,
            norm: state.norm,
            steps: state.steps,
        })
    }

    /// The learner as a [`racing_sim::Policy`] (mode actions), borrowed.
    ///
    /// # Errors
    /// [`MfError::Obs`] for an unusable LiDAR config.
    pub fn driver(&mut self) -> Result<Driver<&mut (dyn Algorithm + 'static)>, MfError> {
        let encoder = crate::obs::ObsEncoder::new(&self.config.env, &self.config.obs)?;
        Ok(Driver::new(
            self.config.algo.name(),
            self.algo.as_mut(),
            encoder,
            self.norm.clone(),
            self.config.action.clone(),
        ))
    }

    /// The learner as a [`racing_sim::Policy`] that owns it (a policy handed to another
    /// program, such as the Python package's `Policy`).
    ///
    /// # Errors
    /// [`MfError::Obs`] for an unusable LiDAR config.
    pub fn into_driver(self) -> Result<Driver<Box<dyn Algorithm>>, MfError> {
        let encoder = crate::obs::ObsEncoder::new(&self.config.env, &self.config.obs)?;
        Ok(Driver::new(
            self.config.algo.name(),
            self.algo,
            encoder,
            self.norm,
            self.config.action,
        ))
    }
}
