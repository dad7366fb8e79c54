//! Every knob of an environment in one place, with racecar_gym-compatible defaults.

use crate::lidar::LidarParams;
use crate::track::WallSource;
use crate::vehicle::VehicleParams;

/// How an episode starts and how long it may last.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeMode {
    /// Training: a random start on the track, [`EnvParams::train_time_limit`] seconds.
    Train,
    /// Evaluation (the paper's protocol): grid start (pole position), [`EnvParams::eval_time_limit`]
    /// seconds, no exploration noise on the policy's side.
    Eval,
}

/// Reward shaping (racecar_gym's `MaximizeProgressTask`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardParams {
    /// Reward per unit of `laps + progress` gained in an agent step (1.0 = one lap). Default 100.
    pub progress_scale: f32,
    /// Reward added on the step the car hits a wall. Default −1.
    pub collision: f32,
    /// Whether a wall hit ends the episode (`terminated`). Default true.
    pub terminate_on_collision: bool,
    /// Whether driving the wrong way for [`RewardParams::wrong_way_limit`] seconds ends the
    /// episode. Default false (racecar_gym does not; the negative progress reward already
    /// punishes it).
    pub terminate_on_wrong_way: bool,
    /// Seconds of continuous wrong-way driving that end the episode when enabled. Default 1.0.
    pub wrong_way_limit: f32,
}

impl Default for RewardParams {
    fn default() -> Self {
        Self {
            progress_scale: 100.0,
            collision: -1.0,
            terminate_on_collision: true,
            terminate_on_wrong_way: false,
            wrong_way_limit: 1.0,
        }
    }
}

/// Parameters of a [`crate::RacingEnv`].
///
/// The control period is `physics_dt · action_repeat`. The paper states 25 ms (40 Hz); with physics
/// at 100 Hz the integer repeats give 20 ms or 30 ms, equally close. The default is 3 (30 ms,
/// 33.3 Hz), the one nearer to racing_dreamer's 40 ms (repeat 4 at 25 Hz, the code the paper's
/// baselines ran) and cheaper per simulated second; set `action_repeat = 4` to reproduce
/// racing_dreamer exactly.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvParams {
    /// Physics step (s). Default 0.01 (100 Hz).
    pub physics_dt: f32,
    /// Physics steps per agent step; the action is held over them. Default 3.
    pub action_repeat: u32,
    /// Episode length limit in training mode (s). Default 20.
    pub train_time_limit: f32,
    /// Episode length limit in evaluation mode (s). Default 40.
    pub eval_time_limit: f32,
    /// Which grid slot evaluation episodes start from (0 = pole position). Default 0.
    pub grid_slot: usize,
    /// Which walls the car collides with, the LiDAR sees and random starts keep clear of:
    /// `mesh`, racecar_gym's wall mesh (the walls its PyBullet car hits; on Austria they stand
    /// 7–10 cm inside the drivable raster's edge), falling back to the raster walls on tracks
    /// without a mesh (ROS maps, centreline CSVs); or `raster`, the contour of the drivable
    /// raster, the walls of this simulator before it read meshes. Default `mesh`.
    pub walls: WallSource,
    /// The LiDAR.
    pub lidar: LidarParams,
    /// The car.
    pub vehicle: VehicleParams,
    /// The reward.
    pub reward: RewardParams,
}

impl Default for EnvParams {
    fn default() -> Self {
        Self {
            physics_dt: 0.01,
            action_repeat: 3,
            train_time_limit: 20.0,
            eval_time_limit: 40.0,
            grid_slot: 0,
            walls: WallSource::default(),
            lidar: LidarParams::default(),
            vehicle: VehicleParams::default(),
            reward: RewardParams::default(),
        }
    }
}

impl EnvParams {
    /// The agent's control period (s).
    pub fn control_period(&self) -> f32 {
        self.physics_dt * self.action_repeat as f32
    }

    /// Checks that the values make sense, naming the first offending field.
    pub fn validate(&self) -> Result<(), crate::SimError> {
        let bad = |name: &'static str, why: &str| {
            Err(crate::SimError::InvalidParam {
                name,
                why: why.to_string(),
            })
        };
        if !(self.physics_dt > 0.0 && self.physics_dt <= 0.05) {
            return bad("physics_dt", "must be in (0, 0.05] s");
        }
        if self.action_repeat == 0 {
            return bad("action_repeat", "must be at least 1");
        }
        let positive = |t: f32| t.is_finite() && t > 0.0;
        if !positive(self.train_time_limit) || !positive(self.eval_time_limit) {
            return bad("time_limit", "episode time limits must be positive");
        }
        if self.lidar.n_rays < 2 {
            return bad("lidar.n_rays", "need at least 2 rays");
        }
        if !(self.lidar.fov > 0.0 && self.lidar.fov < std::f32::consts::TAU) {
            return bad("lidar.fov", "must be in (0, 2π) rad");
        }
        if !(self.lidar.range_min >= 0.0 && self.lidar.range_min < self.lidar.range_max) {
            return bad("lidar.range_min", "need 0 ≤ range_min < range_max");
        }
        if !(0.0..1.0).contains(&self.lidar.noise) {
            return bad("lidar.noise", "must be in [0, 1)");
        }
        let v = &self.vehicle;
        if !(v.mass > 0.0 && v.inertia > 0.0 && v.lf > 0.0 && v.lr > 0.0) {
            return bad("vehicle", "mass, inertia, lf and lr must be positive");
        }
        Ok(())
    }
}
