//! Recording episodes: Foxglove-compatible `.mcap` logs and PNG top views of the driven line.

mod mcap_log;
mod top_view;

pub use mcap_log::{write_mcap, McapChannels};
pub use top_view::{render_top_view, TopViewParams};

use std::path::{Path, PathBuf};

use crate::env::{Action, RacingEnv, Step};
use crate::policy::{run_episode, EpisodeSummary, Policy};
use crate::track::Pose;
use crate::SimError;

/// What [`record_episode`] drove and wrote.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// The episode.
    pub summary: EpisodeSummary,
    /// The `.mcap` log.
    pub mcap: PathBuf,
    /// The PNG of the driven line.
    pub png: PathBuf,
}

impl std::fmt::Display for Recorded {
    /// `progress 1.234, laps 1, collision false; wrote A and B`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.summary;
        write!(
            f,
            "progress {:.3}, laps {}, collision {}; wrote {} and {}",
            s.best_lap_progress,
            s.laps,
            s.collision,
            self.mcap.display(),
            self.png.display()
        )
    }
}

/// Drives one episode of `policy` in `env` (from `seed`) and writes `out/episode.mcap` and
/// `out/trajectory.png`, creating `out`: what `dreamer record` and `model-free record` do.
///
/// # Errors
/// The simulator's errors; [`SimError::Record`] naming a file that cannot be written.
pub fn record_episode(
    env: &mut RacingEnv,
    policy: &mut dyn Policy,
    seed: Option<u64>,
    out: &Path,
) -> Result<Recorded, SimError> {
    let mut log = EpisodeLog::default();
    let summary = run_episode(env, policy, seed, |action, step| log.push(action, step))?;
    std::fs::create_dir_all(out).map_err(|e| SimError::Record {
        path: out.to_path_buf(),
        why: e.to_string(),
    })?;
    let (mcap, png) = (out.join("episode.mcap"), out.join("trajectory.png"));
    let p = env.params();
    write_mcap(&mcap, &log, &p.lidar, p.vehicle.lidar_offset)?;
    render_top_view(&png, env.track(), &log, &TopViewParams::default())?;
    Ok(Recorded { summary, mcap, png })
}

/// One recorded agent step.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Episode time (s).
    pub time: f32,
    /// Car pose.
    pub pose: Pose,
    /// Action applied.
    pub action: Action,
    /// Reward received.
    pub reward: f32,
    /// Unwrapped `laps + progress`.
    pub lap_progress: f32,
    /// Speed (m/s).
    pub speed: f32,
    /// Whether a wall was hit.
    pub collision: bool,
    /// LiDAR ranges (m).
    pub scan: Vec<f32>,
}

/// An episode as a list of frames, filled by [`EpisodeLog::push`] from a step callback.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeLog {
    /// The frames in time order.
    pub frames: Vec<Frame>,
}

impl EpisodeLog {
    /// Appends a step.
    pub fn push(&mut self, action: &Action, step: &Step) {
        self.frames.push(Frame {
            time: step.info.time,
            pose: step.info.pose,
            action: *action,
            reward: step.reward,
            lap_progress: step.info.lap_progress,
            speed: step.info.speed,
            collision: step.info.collision,
            scan: step.obs.scan.clone(),
        });
    }
}
