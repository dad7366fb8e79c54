//! Recording episodes: Foxglove-compatible `.mcap` logs and PNG top views of the driven line.

mod mcap_log;
mod top_view;

pub use mcap_log::{write_mcap, McapChannels};
pub use top_view::{render_top_view, TopViewParams};

use crate::env::{Action, Step};
use crate::track::Pose;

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
