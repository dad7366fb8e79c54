//! A PILCO run: random episodes, then learning iterations until the real-interaction budget
//! (agent steps) is spent; every `run.eval_every` iterations an evaluation on the paper's
//! protocol into `eval.jsonl` at the real step count, every iteration a record in
//! `metrics.jsonl` and a checkpoint.

use std::path::Path;
use std::sync::Arc;

use eval::{EvalProtocol, EvalRecord, Evaluation, RunDir};
use racing_sim::{RacingEnv, Track};
use serde::Serialize;

use crate::checkpoint;
use crate::config::PilcoConfig;
use crate::driver::{rbf_policy, PilcoDriver};
use crate::error::{PilcoRacingError, Result};
use crate::learner::{EpisodeReport, IterationMetrics, LearnState, Learner};

/// A random episode's record (`metrics.jsonl`).
#[derive(Serialize)]
struct RandomEpisodeMetrics<'a> {
    random_episode: u64,
    steps: u64,
    episode: &'a EpisodeReport,
}

/// What the progress callback sees after each iteration.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Real agent steps so far.
    pub steps: u64,
    /// The iteration's record.
    pub metrics: IterationMetrics,
    /// Mean progress of the last evaluation.
    pub last_eval: Option<f32>,
}

/// A PILCO run in its run directory.
pub struct Trainer {
    learner: Learner,
    state: LearnState,
    run_dir: RunDir,
    eval_env: RacingEnv,
    protocol: EvalProtocol,
    last_eval_step: Option<u64>,
}

impl Trainer {
    /// The run of `config` on `track` (`spec`: `--track` and `--start` as given) with `seed` in
    /// `out`; `resume` continues from its newest checkpoint that loads. Appends this
    /// invocation to `invocations.jsonl`.
    ///
    /// # Errors
    /// A run directory of another configuration, an unreadable checkpoint, bad env parameters.
    pub fn new(
        config: PilcoConfig,
        track: Arc<Track>,
        spec: (&str, Option<&str>),
        seed: u64,
        out: &Path,
        resume: bool,
        budget: u64,
    ) -> Result<Self> {
        let run_dir = RunDir::create(out, &config.to_toml())?;
        let ckpts = run_dir.checkpoints_dir();
        let state = if resume && !run::checkpoint::never_written(&ckpts)? {
            let (state, _) = run::checkpoint::resume_point(&ckpts, |p| {
                checkpoint::load(p).map_err(|e| run::RunError::Checkpoint(e.to_string()))
            })?;
            state
        } else {
            LearnState::default()
        };
        let mut invocation = run::Invocation::capture(spec.0, spec.1, seed, resume);
        invocation.resumed_from = resume.then_some(state.steps);
        invocation.budget = Some(budget);
        invocation.append(out)?;
        let protocol = EvalProtocol {
            episodes: config.run.eval_episodes,
            ..EvalProtocol::default()
        };
        let eval_env = protocol.env(track.clone(), &config.env)?;
        let last_eval_step = run_dir.eval_curve()?.last().map(|p| p.step);
        Ok(Self {
            learner: Learner::new(config, track, seed)?,
            state,
            run_dir,
            eval_env,
            protocol,
            last_eval_step,
        })
    }

    /// The run directory.
    pub fn run_dir(&self) -> &RunDir {
        &self.run_dir
    }

    /// What the run has learned so far.
    pub fn state(&self) -> &LearnState {
        &self.state
    }

    /// Drives and learns until `budget` real agent steps, calling `on_progress` after each
    /// iteration; ends with an evaluation of the last policy and marks the run done.
    ///
    /// # Errors
    /// Any PILCO, simulator or I/O error.
    pub fn run(&mut self, budget: u64, mut on_progress: impl FnMut(&Progress)) -> Result<()> {
        let c = self.learner.config().clone();
        let keep = c.run.keep_checkpoints;
        let ckpts = self.run_dir.checkpoints_dir();
        let mut last_eval = None;
        let random_phase = self.state.episodes < c.learn.initial_episodes as u64;
        while self.state.episodes < c.learn.initial_episodes as u64 && self.state.steps < budget {
            let episode = self.learner.random_episode(&mut self.state)?;
            self.run_dir.append_metrics(&RandomEpisodeMetrics {
                random_episode: self.state.episodes,
                steps: self.state.steps,
                episode: &episode,
            })?;
        }
        if random_phase {
            checkpoint::save(&ckpts, keep, &c, &self.state)?;
        }
        while self.state.steps < budget {
            let metrics = self.learner.iterate(&mut self.state)?;
            self.run_dir.append_metrics(&metrics)?;
            if self.state.iterations.is_multiple_of(c.run.eval_every) {
                last_eval = Some(self.evaluate_and_record()?.aggregate.progress.mean as f32);
            }
            checkpoint::save(&ckpts, keep, &c, &self.state)?;
            on_progress(&Progress {
                steps: self.state.steps,
                metrics,
                last_eval,
            });
        }
        if self.state.policy.is_some() && self.last_eval_step != Some(self.state.steps) {
            self.evaluate_and_record()?;
        }
        let curve = self.run_dir.eval_curve()?;
        let best = curve.iter().map(|p| p.progress).fold(f32::NAN, f32::max);
        self.run_dir.mark_done(&format!(
            "{} iterations, {} real agent steps, best evaluation progress {best:.4}",
            self.state.iterations, self.state.steps
        ))?;
        Ok(())
    }

    /// Evaluates the current policy on the paper's protocol and appends it to `eval.jsonl` at
    /// the real step count.
    fn evaluate_and_record(&mut self) -> Result<Evaluation> {
        let mut driver = self.driver()?;
        let evaluation = self.protocol.run(&mut self.eval_env, &mut driver)?;
        self.run_dir
            .append_eval(&EvalRecord::new(self.state.steps, &evaluation))?;
        self.last_eval_step = Some(self.state.steps);
        Ok(evaluation)
    }

    /// The current policy as a driver.
    ///
    /// # Errors
    /// Before the first learning iteration.
    pub fn driver(&self) -> Result<PilcoDriver> {
        let c = self.learner.config();
        let (Some(params), Some(s)) = (&self.state.policy, &self.state.standardiser) else {
            return Err(PilcoRacingError::Checkpoint(
                "no policy yet: evaluate after the first learning iteration".into(),
            ));
        };
        Ok(PilcoDriver::new(
            rbf_policy(c.learn.basis_functions, params)?,
            self.learner.track().clone(),
            c.state.lookahead_m,
            s.clone(),
        ))
    }
}
