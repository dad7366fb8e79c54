//! The paper's evaluation protocol: grid start, a 40 s limit, no exploration noise, N episodes.

use std::sync::Arc;

use racing_sim::{run_episode, EnvParams, EpisodeMode, EpisodeSummary, Policy, RacingEnv, Track};
use serde::{Deserialize, Serialize};

use crate::peak::Stats;
use crate::EvalError;

/// How a stochastic driver picks its action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActMode {
    /// The most likely action (evaluation: no exploration noise).
    Mode,
    /// A sample of the action distribution (training: exploration).
    Sample,
}

/// A [`Policy`] whose actions come from a distribution (learned agents).
///
/// [`Policy`] alone has no notion of exploration; drivers that have one implement this as well,
/// so the protocol can switch them to [`ActMode::Mode`] for evaluation
/// ([`EvalProtocol::run_in_mode`]). Deterministic drivers do not need it.
pub trait Stochastic: Policy {
    /// The current mode.
    fn act_mode(&self) -> ActMode;
    /// Switches the mode.
    fn set_act_mode(&mut self, mode: ActMode);
}

/// The evaluation protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalProtocol {
    /// Episodes per evaluation. Default 5.
    pub episodes: usize,
    /// Episode time limit (s). Default 40, as in the paper.
    pub time_limit: f32,
    /// Seed of the first episode; episode `i` uses `seed + i` (it seeds the LiDAR noise, so the
    /// episodes of one evaluation differ while every evaluation sees the same ones). Default 0.
    pub seed: u64,
}

impl Default for EvalProtocol {
    fn default() -> Self {
        Self {
            episodes: 5,
            time_limit: 40.0,
            seed: 0,
        }
    }
}

/// The paper's metrics of one evaluation episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// The seed the episode was reset with.
    pub seed: u64,
    /// Maximum of laps + lap fraction over the episode (the paper's progress metric).
    pub progress: f32,
    /// Completed laps.
    pub laps: u32,
    /// Durations of the completed laps (s); the first one is timed from the grid start.
    pub lap_times: Vec<f32>,
    /// Whether the episode ended with a wall hit.
    pub collision: bool,
    /// Mean speed over the episode (m/s).
    pub mean_speed: f32,
    /// Episode duration (s).
    pub time: f32,
    /// Agent steps.
    pub steps: u32,
    /// Sum of rewards.
    pub total_reward: f32,
}

impl EpisodeMetrics {
    /// The metrics of `summary`, an episode reset with `seed`.
    pub fn from_summary(seed: u64, summary: &EpisodeSummary) -> Self {
        Self {
            seed,
            progress: summary.best_lap_progress,
            laps: summary.laps,
            lap_times: summary.lap_times.clone(),
            collision: summary.collision,
            mean_speed: summary.mean_speed,
            time: summary.time,
            steps: summary.steps,
            total_reward: summary.total_reward,
        }
    }
}

/// The metrics of one evaluation, aggregated over its episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalAggregate {
    /// Number of episodes.
    pub episodes: usize,
    /// Progress over the episodes; its mean is the evaluation's point on a curve.
    pub progress: Stats,
    /// Episodes that ended with a wall hit.
    pub collisions: usize,
    /// Mean of the episodes' mean speeds (m/s).
    pub mean_speed: f64,
    /// Completed laps over all episodes.
    pub laps: u32,
    /// The fastest lap of any episode (s), if one was completed.
    pub best_lap_time: Option<f32>,
    /// Mean duration of all completed laps (s), if one was completed.
    pub mean_lap_time: Option<f64>,
}

impl EvalAggregate {
    /// Aggregates `episodes`; `None` when there are none.
    pub fn of(episodes: &[EpisodeMetrics]) -> Option<Self> {
        let progress = Stats::of(episodes.iter().map(|e| f64::from(e.progress)))?;
        let laps: Vec<f32> = episodes.iter().flat_map(|e| e.lap_times.clone()).collect();
        Some(Self {
            episodes: episodes.len(),
            progress,
            collisions: episodes.iter().filter(|e| e.collision).count(),
            mean_speed: Stats::of(episodes.iter().map(|e| f64::from(e.mean_speed)))?.mean,
            laps: episodes.iter().map(|e| e.laps).sum(),
            best_lap_time: laps.iter().copied().reduce(f32::min),
            mean_lap_time: Stats::of(laps.iter().map(|&t| f64::from(t))).map(|s| s.mean),
        })
    }
}

/// The result of one evaluation: every episode and their aggregate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The driver's [`Policy::name`].
    pub policy: String,
    /// The track's name.
    pub track: String,
    /// The episodes, in seed order.
    pub episodes: Vec<EpisodeMetrics>,
    /// Their aggregate.
    pub aggregate: EvalAggregate,
}

impl EvalProtocol {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), EvalError> {
        if self.episodes == 0 {
            return Err(EvalError::Protocol("episodes must be at least 1".into()));
        }
        if !(self.time_limit.is_finite() && self.time_limit > 0.0) {
            return Err(EvalError::Protocol(format!(
                "time_limit must be positive, got {}",
                self.time_limit
            )));
        }
        Ok(())
    }

    /// `params` with the protocol's time limit as the evaluation time limit.
    pub fn env_params(&self, params: &EnvParams) -> EnvParams {
        EnvParams {
            eval_time_limit: self.time_limit,
            ..params.clone()
        }
    }

    /// An evaluation environment on `track`: `params` with the protocol's time limit, in
    /// [`EpisodeMode::Eval`] (grid start).
    pub fn env(&self, track: Arc<Track>, params: &EnvParams) -> Result<RacingEnv, EvalError> {
        self.validate()?;
        Ok(RacingEnv::new(
            track,
            self.env_params(params),
            EpisodeMode::Eval,
        )?)
    }

    /// Runs the protocol's episodes of `policy` in `env`, which must be an evaluation environment
    /// with the protocol's time limit (see [`EvalProtocol::env`]): reusing one environment across
    /// evaluations saves rebuilding its LiDAR caster.
    ///
    /// The policy is used as it is; a [`Stochastic`] one should go through
    /// [`EvalProtocol::run_in_mode`].
    pub fn run(
        &self,
        env: &mut RacingEnv,
        policy: &mut dyn Policy,
    ) -> Result<Evaluation, EvalError> {
        self.validate()?;
        if env.mode() != EpisodeMode::Eval {
            return Err(EvalError::Protocol(
                "the environment is in training mode; evaluation starts from the grid".into(),
            ));
        }
        if env.time_limit() != self.time_limit {
            return Err(EvalError::Protocol(format!(
                "the environment's time limit is {} s, the protocol's {} s",
                env.time_limit(),
                self.time_limit
            )));
        }
        let mut episodes = Vec::with_capacity(self.episodes);
        for i in 0..self.episodes as u64 {
            let seed = self.seed.wrapping_add(i);
            let summary = run_episode(env, policy, Some(seed), |_, _| {})?;
            episodes.push(EpisodeMetrics::from_summary(seed, &summary));
        }
        let aggregate = EvalAggregate::of(&episodes).expect("validate: at least one episode");
        Ok(Evaluation {
            policy: policy.name().to_string(),
            track: env.track().name.clone(),
            episodes,
            aggregate,
        })
    }

    /// [`EvalProtocol::run`] with `policy` switched to [`ActMode::Mode`], restoring its previous
    /// mode afterwards (also when the evaluation fails).
    pub fn run_in_mode<P: Stochastic>(
        &self,
        env: &mut RacingEnv,
        policy: &mut P,
    ) -> Result<Evaluation, EvalError> {
        let before = policy.act_mode();
        policy.set_act_mode(ActMode::Mode);
        let result = self.run(env, policy);
        policy.set_act_mode(before);
        result
    }

    /// Builds the environment and runs the protocol: [`EvalProtocol::env`] then
    /// [`EvalProtocol::run`].
    pub fn evaluate(
        &self,
        track: Arc<Track>,
        params: &EnvParams,
        policy: &mut dyn Policy,
    ) -> Result<Evaluation, EvalError> {
        let mut env = self.env(track, params)?;
        self.run(&mut env, policy)
    }
}
