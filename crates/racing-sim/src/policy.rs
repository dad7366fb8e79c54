//! The interface every driver implements, and a plain episode runner.

use crate::env::{Action, Obs, RacingEnv, Step};
use crate::SimError;

/// A driver: classical controller or learned agent.
///
/// `reset` is called at the start of every episode (recurrent agents clear their state);
/// `act` maps the latest observation to `[motor, steering]`.
pub trait Policy {
    /// A short name for tables and logs.
    fn name(&self) -> &str;
    /// Prepares for a new episode.
    fn reset(&mut self) {}
    /// Chooses the next action.
    fn act(&mut self, obs: &Obs) -> Action;
}

/// How one episode went.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    /// Maximum `laps + progress` over the episode (the paper's metric).
    pub best_lap_progress: f32,
    /// Completed laps.
    pub laps: u32,
    /// Durations of the completed laps (s).
    pub lap_times: Vec<f32>,
    /// Whether the episode ended with a wall hit.
    pub collision: bool,
    /// Sum of rewards.
    pub total_reward: f32,
    /// Episode duration (s).
    pub time: f32,
    /// Agent steps.
    pub steps: u32,
    /// Mean speed over the episode (m/s).
    pub mean_speed: f32,
}

/// Runs one episode of `policy` from `env.reset(seed)` until it terminates or is truncated,
/// calling `on_step` after every step (for logging or recording).
pub fn run_episode(
    env: &mut RacingEnv,
    policy: &mut dyn Policy,
    seed: Option<u64>,
    mut on_step: impl FnMut(&Action, &Step),
) -> Result<EpisodeSummary, SimError> {
    policy.reset();
    let mut obs = env.reset(seed);
    let mut total_reward = 0.0;
    let mut speed_sum = 0.0;
    loop {
        let action = policy.act(&obs);
        let step = env.step(action)?;
        on_step(&action, &step);
        total_reward += step.reward;
        speed_sum += step.info.speed;
        if step.done() {
            let info = &step.info;
            return Ok(EpisodeSummary {
                best_lap_progress: info.best_lap_progress,
                laps: info.laps,
                lap_times: info.lap_times.clone(),
                collision: step.terminated && info.collision,
                total_reward,
                time: info.time,
                steps: info.steps,
                mean_speed: speed_sum / info.steps.max(1) as f32,
            });
        }
        obs = step.obs;
    }
}
