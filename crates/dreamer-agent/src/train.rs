//! The training loop: prefill, collect, train every `train_every` steps, evaluate, checkpoint.
//!
//! Everything random descends from the run seed: the weights, the training generator (batches,
//! latent and imagination noise), the acting generator, and episode `k`'s environment seed
//! (`seed · 1_000_003 + k`). Checkpoints are taken between episodes, so `--resume` continues
//! with the same numbers an uninterrupted run would produce (same thread count).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use classical::FollowTheGap;
use eval::{ActMode, EvalProtocol, EvalRecord, RunDir, Stochastic};
use racing_sim::{EpisodeMode, Obs, Policy, RacingEnv, Step, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::{explore, Agent};
use crate::checkpoint::{self, Counters, EpisodeStats, RngState, TrainState};
use crate::metrics::Losses;
use crate::replay::{Episode, Replay};
use crate::{AgentError, DreamerConfig, EvalAction, PrefillPolicy};

/// One line of `metrics.jsonl`: a training round.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRecord {
    /// Agent steps so far.
    pub step: u64,
    /// Gradient updates so far.
    pub train_steps: u64,
    /// Wall time since the run started (s), resumed runs included.
    pub wall_s: f64,
    /// Agent steps per second of wall time since the previous round.
    pub fps: f64,
    /// Mean of each loss over the round's updates.
    pub loss: Losses,
    /// Seconds of the round spent in the simulator and acting, and in training.
    pub time: PhaseTimes,
    /// The training episodes that ended since the previous round.
    pub episodes: EpisodeStats,
}

/// Where the wall time of a round went.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Acting and simulating (s).
    pub env_s: f64,
    /// Sampling batches (s).
    pub batch_s: f64,
    /// Gradient updates (s).
    pub train_s: f64,
    /// Evaluations (s).
    pub eval_s: f64,
}

/// What a run is asked to do.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// The settings (ignored on resume: the run's saved config is used).
    pub config: DreamerConfig,
    /// The track.
    pub track: Arc<Track>,
    /// The run seed.
    pub seed: u64,
    /// The run directory.
    pub out: PathBuf,
    /// Continue the run in `out` from its newest checkpoint.
    pub resume: bool,
    /// Overrides `train.steps` (also on resume, to extend a run).
    pub steps: Option<u64>,
    /// Stop after this many agent steps in this process (tests of resume); `None` = finish.
    pub stop_after: Option<u64>,
}

/// Reports progress (the command line draws a bar from it).
pub trait Progress {
    /// Called after every agent step.
    fn step(&mut self, _counters: &Counters, _total: u64) {}
    /// Called after every evaluation with the mean progress.
    fn eval(&mut self, _step: u64, _progress: f32) {}
    /// Called after every training round with its `metrics.jsonl` line.
    fn round(&mut self, _record: &MetricsRecord) {}
}

/// A progress reporter that reports nothing.
pub struct Silent;
impl Progress for Silent {}

/// A training run in a run directory.
pub struct Trainer {
    /// The agent.
    pub agent: Agent,
    /// Its replay.
    pub replay: Replay,
    /// Counters.
    pub counters: Counters,
    run: RunDir,
    env: RacingEnv,
    eval_env: RacingEnv,
    rng: ChaCha8Rng,
    seed: u64,
    total: u64,
    started: Instant,
    last_round: (u64, f64),
    times: PhaseTimes,
}

impl Trainer {
    /// Creates the run directory (or opens it to resume).
    ///
    /// # Errors
    /// [`AgentError::Checkpoint`] when resuming a run without checkpoint, or starting one in a
    /// directory that already holds a run; [`AgentError::Eval`] for run-directory failures.
    pub fn new(opts: &TrainOptions) -> Result<Self, AgentError> {
        let (run, restored) = if opts.resume {
            let run = RunDir::open(&opts.out)?;
            if checkpoint::never_written(&run)? {
                // Stopped before its first checkpoint: nothing to continue from, so the run
                // starts again from its saved config (the same seed gives the same numbers),
                // and the log lines of the lost start are dropped.
                let path = run.config_path();
                let config =
                    DreamerConfig::from_resolved_toml(&run.config()?, &path.display().to_string())?;
                truncate_logs(&run, None)?;
                (run, Err(config))
            } else {
                let restored = checkpoint::resume_point(&run, opts.track.clone(), opts.seed)?;
                (run, Ok(restored))
            }
        } else {
            if opts.out.join("config.toml").exists() {
                return Err(AgentError::Checkpoint(format!(
                    "{} already holds a run; pass --resume to continue it or choose another --out",
                    opts.out.display()
                )));
            }
            let run = RunDir::create(&opts.out, &opts.config.to_toml())?;
            (run, Err(opts.config.clone()))
        };
        // `Ok`: continue from a checkpoint; `Err`: start fresh with this config.
        let (config, agent, replay, counters, rng) = match restored {
            Ok(r) => {
                let mut agent = r.agent;
                agent.set_acting_rng(
                    r.state
                        .acting_rng
                        .restore()
                        .map_err(AgentError::Checkpoint)?,
                );
                truncate_logs(&run, Some(r.state.counters.env_steps))?;
                let rng = r
                    .state
                    .train_rng
                    .restore()
                    .map_err(AgentError::Checkpoint)?;
                (r.config, agent, r.replay, r.state.counters, rng)
            }
            Err(config) => {
                let agent = Agent::new(&config, opts.track.clone(), opts.seed)?;
                let replay = Replay::new(config.env.lidar.n_rays, config.train.replay_capacity);
                let rng = ChaCha8Rng::seed_from_u64(opts.seed.wrapping_mul(0x9e37_79b9) ^ 0x7a11);
                (config, agent, replay, Counters::default(), rng)
            }
        };
        let env = RacingEnv::new(opts.track.clone(), config.env.clone(), EpisodeMode::Train)?;
        let protocol = eval_protocol(&config);
        let eval_env = protocol.env(opts.track.clone(), &config.env)?;
        let total = opts.steps.unwrap_or(config.train.steps);
        Ok(Trainer {
            agent,
            replay,
            counters,
            run,
            env,
            eval_env,
            rng,
            seed: opts.seed,
            total,
            started: Instant::now(),
            last_round: (0, 0.0),
            times: PhaseTimes::default(),
        })
    }

    /// The run directory.
    pub fn run_dir(&self) -> &RunDir {
        &self.run
    }

    fn wall(&self) -> f64 {
        self.counters.wall_s + self.started.elapsed().as_secs_f64()
    }

    /// Trains until `train.steps` (or `stop_after` more steps), evaluating and checkpointing
    /// on the way; marks the run done when finished. Returns whether it finished.
    ///
    /// # Errors
    /// Any simulator, training, evaluation or file error.
    pub fn run(
        &mut self,
        stop_after: Option<u64>,
        progress: &mut dyn Progress,
    ) -> Result<bool, AgentError> {
        let stop_at = stop_after.map(|n| self.counters.env_steps + n);
        self.last_round = (self.counters.env_steps, self.wall());
        // The final checkpoint comes after the final evaluation (`next_eval` is then
        // `u64::MAX`): resuming a finished run adds nothing, and extending one (`--steps`)
        // evaluates on the schedule again.
        let finished = self.counters.next_eval == u64::MAX;
        if finished && self.counters.env_steps >= self.total {
            return Ok(true);
        }
        if finished {
            self.counters.next_eval = next_multiple(
                self.counters.env_steps,
                self.agent.config.schedule.eval_every,
            );
        }
        if !self.counters.prefilled {
            self.prefill(progress)?;
        }
        let s = self.agent.config.schedule.clone();
        while self.counters.env_steps < self.total {
            if stop_at.is_some_and(|n| self.counters.env_steps >= n) {
                return Ok(false);
            }
            if self.counters.env_steps >= self.counters.next_eval {
                self.evaluate(progress)?;
                self.counters.next_eval = next_multiple(self.counters.env_steps, s.eval_every);
            }
            if self.counters.env_steps >= self.counters.next_checkpoint {
                self.counters.next_checkpoint =
                    next_multiple(self.counters.env_steps, s.checkpoint_every);
                self.checkpoint()?;
            }
            self.agent_episode(progress)?;
        }
        self.evaluate(progress)?;
        self.counters.next_eval = u64::MAX;
        self.checkpoint()?;
        self.run.mark_done(&format!(
            "{} agent steps, {} updates, {:.0} s",
            self.counters.env_steps,
            self.counters.train_steps,
            self.wall()
        ))?;
        Ok(true)
    }

    fn episode_seed(&self) -> u64 {
        self.seed
            .wrapping_mul(1_000_003)
            .wrapping_add(self.counters.episodes)
    }

    /// Fills the replay with the prefill driver, then pretrains.
    fn prefill(&mut self, progress: &mut dyn Progress) -> Result<(), AgentError> {
        let t = self.agent.config.train.clone();
        let mut ftg = FollowTheGap::default().with_vehicle(&self.agent.config.env.vehicle);
        let started = Instant::now();
        while self.counters.env_steps < t.prefill.min(self.total) {
            let mut obs = self.env.reset(Some(self.episode_seed()));
            ftg.reset();
            let mut ep = Episode::default();
            ep.push(&obs.scan, obs.pose, [0.0; 2], 0.0, false);
            loop {
                let a = match t.prefill_policy {
                    PrefillPolicy::FollowTheGap => ftg.act(&obs),
                    PrefillPolicy::Random => [
                        self.rng.random_range(-1.0..1.0),
                        self.rng.random_range(-1.0..1.0),
                    ],
                };
                let a = explore(a, t.expl_noise, &mut self.rng);
                // Stored as the actor would have acted, and driven as that maps back.
                let a = self.agent.to_actor(a);
                let step = self.env.step(self.agent.to_env(a))?;
                let done = step.terminated || step.truncated;
                obs = self.record_step(&mut ep, a, step, progress);
                // A run shorter than the first prefill episode stops where it was asked to, as
                // an agent episode does (a run that outlasts the prefill episodes cuts none).
                if done || self.counters.env_steps >= self.total {
                    break;
                }
            }
            self.finish_episode(ep);
        }
        self.times.env_s += started.elapsed().as_secs_f64();
        self.train_round(t.pretrain, progress)?;
        self.counters.prefilled = true;
        self.counters.next_train = self.counters.env_steps + t.train_every;
        self.counters.next_eval = self.counters.env_steps;
        self.counters.next_checkpoint = next_multiple(
            self.counters.env_steps,
            self.agent.config.schedule.checkpoint_every,
        );
        Ok(())
    }

    /// One training episode of the agent, with training rounds at their steps.
    fn agent_episode(&mut self, progress: &mut dyn Progress) -> Result<(), AgentError> {
        let train_every = self.agent.config.train.train_every;
        let mut obs = self.env.reset(Some(self.episode_seed()));
        self.agent.reset();
        self.agent.set_act_mode(ActMode::Sample);
        let mut ep = Episode::default();
        ep.push(&obs.scan, obs.pose, [0.0; 2], 0.0, false);
        let mut env_time = Instant::now();
        loop {
            let env_action = self.agent.try_act(&obs.scan)?;
            let a = self.agent.last_action();
            let step = self.env.step(env_action)?;
            let done = step.terminated || step.truncated;
            obs = self.record_step(&mut ep, a, step, progress);
            if self.counters.env_steps >= self.counters.next_train {
                self.times.env_s += env_time.elapsed().as_secs_f64();
                let n = self.agent.config.train.train_steps;
                self.train_round(n, progress)?;
                self.counters.next_train += train_every;
                env_time = Instant::now();
            }
            if done || self.counters.env_steps >= self.total {
                break;
            }
        }
        self.times.env_s += env_time.elapsed().as_secs_f64();
        self.counters.round_episodes.add(&ep);
        self.finish_episode(ep);
        Ok(())
    }

    /// Appends `step` (reached with actor-space action `a`) to `ep`, counts it, and returns the
    /// observation to act on next.
    fn record_step(
        &mut self,
        ep: &mut Episode,
        a: [f32; 2],
        step: Step,
        progress: &mut dyn Progress,
    ) -> Obs {
        ep.push(
            &step.obs.scan,
            step.obs.pose,
            a,
            step.reward,
            step.terminated,
        );
        self.counters.env_steps += 1;
        progress.step(&self.counters, self.total);
        step.obs
    }

    /// Stores a finished episode.
    fn finish_episode(&mut self, ep: Episode) {
        self.replay.add(ep);
        self.counters.episodes += 1;
    }

    /// `n` gradient updates, logged as one metrics line.
    fn train_round(&mut self, n: u64, progress: &mut dyn Progress) -> Result<(), AgentError> {
        // Sums and counts: a diagnostic is NaN on a batch that does not define it, and the
        // round's mean skips those batches (and the key, where no batch defined it).
        let mut sums: BTreeMap<String, (f64, u32)> = BTreeMap::new();
        for _ in 0..n {
            let t0 = Instant::now();
            let batch = self.agent.sample_batch(&self.replay, &mut self.rng)?;
            let t1 = Instant::now();
            let learn_behavior =
                self.counters.train_steps >= self.agent.config.train.behavior_warmup;
            let losses = self
                .agent
                .train_step(&batch, learn_behavior, &mut self.rng)
                .map_err(|e| self.locate_divergence(e))?;
            self.times.batch_s += (t1 - t0).as_secs_f64();
            self.times.train_s += t1.elapsed().as_secs_f64();
            for (k, v) in losses {
                let e = sums.entry(k).or_insert((0.0, 0));
                if v.is_finite() {
                    e.0 += f64::from(v);
                    e.1 += 1;
                }
            }
            self.counters.train_steps += 1;
        }
        if n == 0 {
            return Ok(());
        }
        let wall = self.wall();
        let (s0, w0) = self.last_round;
        let fps = (self.counters.env_steps - s0) as f64 / (wall - w0).max(1e-9);
        self.last_round = (self.counters.env_steps, wall);
        let record = MetricsRecord {
            step: self.counters.env_steps,
            train_steps: self.counters.train_steps,
            wall_s: wall,
            fps,
            loss: sums
                .into_iter()
                .filter(|(_, (_, count))| *count > 0)
                .map(|(k, (sum, count))| (k, (sum / f64::from(count)) as f32))
                .collect(),
            time: std::mem::take(&mut self.times),
            episodes: std::mem::take(&mut self.counters.round_episodes),
        };
        self.run.append_metrics(&record)?;
        progress.round(&record);
        Ok(())
    }

    /// Evaluates in each of `schedule.eval_actions`: the first into `eval.jsonl`, the others
    /// into `eval_<mode>.jsonl`.
    fn evaluate(&mut self, progress: &mut dyn Progress) -> Result<(), AgentError> {
        let t0 = Instant::now();
        let protocol = eval_protocol(&self.agent.config);
        let actions = self.agent.config.schedule.eval_actions.clone();
        for (i, &action) in actions.iter().enumerate() {
            self.agent.set_eval_action(action);
            let evaluation = protocol.run_in_mode(&mut self.eval_env, &mut self.agent)?;
            let record = EvalRecord::new(self.counters.env_steps, &evaluation);
            if i == 0 {
                self.run.append_eval(&record)?;
                progress.eval(self.counters.env_steps, record.progress);
            } else {
                eval::append_jsonl(&extra_eval_path(&self.run, action), &record)?;
            }
        }
        self.agent.set_eval_action(actions[0]);
        self.times.eval_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// A divergence error with where it happened and what is kept: the update and agent step,
    /// and the newest checkpoint (nothing is saved after a divergence, so it is the last good one).
    fn locate_divergence(&self, e: AgentError) -> AgentError {
        let AgentError::Diverged(what) = e else {
            return e;
        };
        let last = checkpoint::list(&self.run.checkpoints_dir())
            .ok()
            .and_then(|l| l.last().cloned());
        let kept = match last {
            Some(c) => format!(
                "the last good checkpoint, {}, is kept and `--resume` continues from it",
                c.display()
            ),
            None => "no checkpoint was written yet".to_string(),
        };
        AgentError::Diverged(format!(
            "at update {} (agent step {}): {what}; the run stops, {kept}",
            self.counters.train_steps + 1,
            self.counters.env_steps
        ))
    }

    fn checkpoint(&mut self) -> Result<(), AgentError> {
        let state = TrainState {
            counters: Counters {
                wall_s: self.wall(),
                ..self.counters.clone()
            },
            train_rng: RngState::of(&self.rng),
            acting_rng: RngState::of(self.agent.acting_rng()),
        };
        checkpoint::save(
            &self.run.checkpoints_dir(),
            &self.agent,
            &self.replay,
            &state,
            self.agent.config.schedule.keep_checkpoints,
        )?;
        Ok(())
    }
}

/// The paper's evaluation protocol with the config's episode count and time limit.
pub fn eval_protocol(config: &DreamerConfig) -> EvalProtocol {
    EvalProtocol {
        episodes: config.schedule.eval_episodes,
        time_limit: config.env.eval_time_limit,
        ..EvalProtocol::default()
    }
}

/// Where evaluations in a further mode of `schedule.eval_actions` go: `eval_<mode>.jsonl`.
pub fn extra_eval_path(run: &RunDir, action: EvalAction) -> PathBuf {
    run.path().join(format!("eval_{}.jsonl", action.name()))
}

/// The smallest multiple of `every` above `step`.
fn next_multiple(step: u64, every: u64) -> u64 {
    (step / every + 1) * every
}

/// Drops log lines written after the checkpoint a run resumes from, at agent step `step`
/// (`None`: every line, for a run that starts over); they will be written again.
fn truncate_logs(run: &RunDir, step: Option<u64>) -> Result<(), AgentError> {
    let kept = |s: u64| step.is_some_and(|step| s <= step);
    let metrics = run.read_metrics::<MetricsRecord>()?;
    let keep_m: Vec<_> = metrics
        .records
        .into_iter()
        .filter(|r| kept(r.step))
        .collect();
    nn::checkpoint::write_atomic(&run.metrics_path(), jsonl(&keep_m).as_bytes())?;
    // `eval.jsonl` always, and the further modes' logs where the run wrote them.
    let extra = EvalAction::ALL
        .map(|a| extra_eval_path(run, a))
        .into_iter()
        .filter(|p| p.exists());
    for path in std::iter::once(run.eval_path()).chain(extra) {
        let records = eval::read_jsonl::<EvalRecord>(&path)?.records;
        let keep: Vec<_> = records.into_iter().filter(|r| kept(r.step)).collect();
        nn::checkpoint::write_atomic(&path, jsonl(&keep).as_bytes())?;
    }
    Ok(())
}

fn jsonl<T: Serialize>(records: &[T]) -> String {
    records
        .iter()
        .map(|r| serde_json::to_string(r).expect("record serialises") + "\n")
        .collect()
}
