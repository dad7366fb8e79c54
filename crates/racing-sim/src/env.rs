//! The Gymnasium-style environment: `reset(seed) -> Obs`, `step(action) -> Step`.

use std::sync::Arc;

use glam::Vec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::lidar::{CastScratch, SegmentCaster};
use crate::params::{EnvParams, EpisodeMode};
use crate::race::{is_wrong_way, RaceTracker};
use crate::track::{Pose, Track};
use crate::vehicle::{BodyVelocity, Vehicle};
use crate::SimError;

/// An action: `[motor, steering]`, each in `[-1, 1]`.
///
/// `motor > 0` accelerates towards the top speed with `motor · max_accel`, `motor < 0` brakes
/// (never reverses); `steering · max_steer` is the target wheel angle, positive = left.
/// Components outside `[-1, 1]` are clamped (and counted in [`Info::clamped_actions`]).
pub type Action = [f32; 2];

/// What the car senses after a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obs {
    /// LiDAR ranges (m), `n_rays` values, noise applied, in the order of `LidarParams::layout`:
    /// ROS (right to left) by default, clockwise from the left in the racecar_gym layouts.
    pub scan: Vec<f32>,
    /// The car's pose (centre of gravity). State-based controllers use it; LiDAR agents do not.
    pub pose: Pose,
    /// Body-frame velocity.
    pub velocity: BodyVelocity,
    /// Front-wheel angle (rad).
    pub steer: f32,
}

/// Everything else about a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Info {
    /// The car's pose.
    pub pose: Pose,
    /// Speed over ground (m/s).
    pub speed: f32,
    /// Position along the lap in `[0, 1)`.
    pub progress: f32,
    /// Completed laps.
    pub laps: u32,
    /// Unwrapped `laps + progress` now.
    pub lap_progress: f32,
    /// Maximum `laps + progress` so far this episode: the paper's metric.
    pub best_lap_progress: f32,
    /// Whether the car hit a wall in this step.
    pub collision: bool,
    /// Whether the car drives against the track direction.
    pub wrong_way: bool,
    /// Durations of the completed laps (s).
    pub lap_times: Vec<f32>,
    /// Episode time (s).
    pub time: f32,
    /// Agent steps taken this episode.
    pub steps: u32,
    /// Action components clamped into `[-1, 1]` so far this episode.
    pub clamped_actions: u32,
}

/// The result of [`RacingEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: Obs,
    /// Reward of the step.
    pub reward: f32,
    /// The episode ended inside the MDP (wall hit, or wrong way when enabled).
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
    /// Diagnostics.
    pub info: Info,
}

impl Step {
    /// Whether the episode is over either way.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A step without its observation: what [`RacingEnv::step_into`] writes beside the observation
/// it writes into the caller's buffer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    /// Reward of the step.
    pub reward: f32,
    /// The episode ended inside the MDP (wall hit, or wrong way when enabled).
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
    /// Diagnostics.
    pub info: Info,
}

impl Outcome {
    /// Whether the episode is over either way.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// One car on one track.
pub struct RacingEnv {
    params: EnvParams,
    mode: EpisodeMode,
    track: Arc<Track>,
    caster: Arc<SegmentCaster>,
    vehicle: Vehicle,
    scratch: CastScratch,
    rng: ChaCha8Rng,
    race: Option<RaceTracker>,
    time: f32,
    physics_steps: u64,
    steps: u32,
    clamped: u32,
    wrong_way_time: f32,
    done: bool,
}

impl RacingEnv {
    /// Creates an environment on `track`.
    pub fn new(track: Arc<Track>, params: EnvParams, mode: EpisodeMode) -> Result<Self, SimError> {
        params.validate()?;
        let caster = SegmentCaster::for_track(params.lidar.clone(), &track, params.walls);
        Ok(Self::with_caster(track, Arc::new(caster), params, mode))
    }

    /// Creates an environment sharing a prepared caster (cheap: used by [`crate::VecEnv`]).
    pub(crate) fn with_caster(
        track: Arc<Track>,
        caster: Arc<SegmentCaster>,
        params: EnvParams,
        mode: EpisodeMode,
    ) -> Self {
        let start = track.grid_starts.first().copied().unwrap_or_default();
        let vehicle = Vehicle::new(
            params.vehicle.clone(),
            track.walls_for(params.walls),
            params.physics_dt,
            start,
        );
        Self {
            params,
            mode,
            track,
            caster,
            vehicle,
            scratch: CastScratch::default(),
            rng: ChaCha8Rng::seed_from_u64(0),
            race: None,
            time: 0.0,
            physics_steps: 0,
            steps: 0,
            clamped: 0,
            wrong_way_time: 0.0,
            done: true,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &EnvParams {
        &self.params
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// The caster (for sharing with other environments on the same track).
    pub fn caster(&self) -> &Arc<SegmentCaster> {
        &self.caster
    }

    /// Training or evaluation episodes.
    pub fn mode(&self) -> EpisodeMode {
        self.mode
    }

    /// Switches between training and evaluation episodes from the next reset on.
    pub fn set_mode(&mut self, mode: EpisodeMode) {
        self.mode = mode;
    }

    /// The episode time limit of the current mode (s).
    pub fn time_limit(&self) -> f32 {
        match self.mode {
            EpisodeMode::Train => self.params.train_time_limit,
            EpisodeMode::Eval => self.params.eval_time_limit,
        }
    }

    /// Starts an episode. `Some(seed)` reseeds the environment's random generator (LiDAR noise,
    /// random starts); `None` continues its stream. Same seed → same episode.
    pub fn reset(&mut self, seed: Option<u64>) -> Obs {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let start = match self.mode {
            EpisodeMode::Eval => {
                let slots = &self.track.grid_starts;
                slots
                    .get(self.params.grid_slot.min(slots.len().saturating_sub(1)))
                    .copied()
                    .unwrap_or_default()
            }
            EpisodeMode::Train => self
                .track
                .random_start_for(self.params.walls, &mut self.rng),
        };
        self.reset_to(start)
    }

    /// Starts an episode from an explicit pose (keeps the random stream).
    pub fn reset_to(&mut self, start: Pose) -> Obs {
        self.vehicle.reset(start);
        self.race = Some(RaceTracker::new(&self.track.centreline, start.position()));
        self.time = 0.0;
        self.physics_steps = 0;
        self.steps = 0;
        self.clamped = 0;
        self.wrong_way_time = 0.0;
        self.done = false;
        self.observe()
    }

    /// Applies `action` for one control period.
    pub fn step(&mut self, action: Action) -> Result<Step, SimError> {
        let mut obs = Obs::default();
        let mut outcome = Outcome::default();
        self.step_into(action, &mut obs, &mut outcome)?;
        let Outcome {
            reward,
            terminated,
            truncated,
            info,
        } = outcome;
        Ok(Step {
            obs,
            reward,
            terminated,
            truncated,
            info,
        })
    }

    /// [`RacingEnv::step`] writing into the caller's buffers: the observation into `obs` and
    /// the rest into `outcome`, reusing their allocations (the scan, the lap times). The same
    /// numbers as `step`. On an error neither is touched.
    pub fn step_into(
        &mut self,
        action: Action,
        obs: &mut Obs,
        outcome: &mut Outcome,
    ) -> Result<(), SimError> {
        for (index, &value) in action.iter().enumerate() {
            if !value.is_finite() {
                return Err(SimError::NonFiniteAction {
                    action,
                    index,
                    value,
                });
            }
        }
        if self.done {
            return Err(SimError::NeedsReset);
        }
        let clamped = action.map(|a| a.clamp(-1.0, 1.0));
        self.clamped += clamped.iter().zip(&action).filter(|(c, a)| c != a).count() as u32;

        let mut collision = false;
        for _ in 0..self.params.action_repeat {
            collision |= self.vehicle.step(clamped[0], clamped[1]) > 0;
        }
        // Time from whole physics steps: adding 0.01 s in f32 thousands of times drifts.
        self.physics_steps += self.params.action_repeat as u64;
        self.time = (self.physics_steps as f64 * self.params.physics_dt as f64) as f32;
        collision |= self.vehicle.in_contact();
        self.steps += 1;

        let pose = self.vehicle.pose();
        // The whole limit is driven: with a 30 ms period, 40 s end after 1334 steps (40.02 s).
        let limit_steps = (self.time_limit() / self.params.control_period() - 1e-3).ceil() as u32;
        let race = self.race.as_mut().expect("reset sets the tracker");
        let before = race.lap_progress();
        let state = race.update(&self.track.centreline, pose.position(), self.time);
        let heading = self
            .track
            .centreline
            .heading_at(state.progress * self.track.centreline.length);
        let velocity = self.vehicle.body_velocity();
        let (s, c) = pose.yaw.sin_cos();
        let world_velocity = Vec2::new(
            c * velocity.vx - s * velocity.vy,
            s * velocity.vx + c * velocity.vy,
        );
        let wrong_way = is_wrong_way(world_velocity, heading);
        self.wrong_way_time = if wrong_way {
            self.wrong_way_time + self.params.control_period()
        } else {
            0.0
        };

        let rp = &self.params.reward;
        let mut reward = rp.progress_scale * (state.lap_progress - before);
        if collision {
            reward += rp.collision;
        }
        let terminated = (collision && rp.terminate_on_collision)
            || (rp.terminate_on_wrong_way && self.wrong_way_time >= rp.wrong_way_limit);
        let truncated = !terminated && self.steps >= limit_steps;
        self.done = terminated || truncated;

        let info = &mut outcome.info;
        info.lap_times.clear();
        info.lap_times.extend_from_slice(race.lap_times());
        info.pose = pose;
        info.speed = velocity.speed();
        info.progress = state.progress;
        info.laps = state.laps;
        info.lap_progress = state.lap_progress;
        info.best_lap_progress = state.best_lap_progress;
        info.collision = collision;
        info.wrong_way = wrong_way;
        info.time = self.time;
        info.steps = self.steps;
        info.clamped_actions = self.clamped;
        outcome.reward = reward;
        outcome.terminated = terminated;
        outcome.truncated = truncated;
        self.observe_into(obs);
        Ok(())
    }

    /// Whether the current episode is over (or none was started).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// An exact (noise-free, unclipped) scan from the car's current LiDAR position into `out`, in
    /// the layout's order; up to `LidarParams::no_hit_range` (15.25 m in the racecar_gym layouts).
    pub fn exact_scan(&mut self, out: &mut [f32]) {
        let (origin, yaw) = self.lidar_pose();
        self.caster.scan(origin, yaw, out, &mut self.scratch);
    }

    fn lidar_pose(&self) -> (Vec2, f32) {
        let pose = self.vehicle.pose();
        let (s, c) = pose.yaw.sin_cos();
        let offset = self.params.vehicle.lidar_offset;
        (pose.position() + offset * Vec2::new(c, s), pose.yaw)
    }

    fn observe(&mut self) -> Obs {
        let mut obs = Obs::default();
        self.observe_into(&mut obs);
        obs
    }

    /// The current observation into `obs`, reusing its scan's allocation.
    fn observe_into(&mut self, obs: &mut Obs) {
        let mut scan = std::mem::take(&mut obs.scan);
        scan.resize(self.params.lidar.n_rays, 0.0);
        self.exact_scan(&mut scan);
        self.params.lidar.apply_noise(&mut scan, &mut self.rng);
        *obs = Obs {
            scan,
            pose: self.vehicle.pose(),
            velocity: self.vehicle.body_velocity(),
            steer: self.vehicle.actuators().steer,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::WallSource;

    /// A copy of a shipped track folder without its wall mesh: the track as it loaded before
    /// mesh walls existed.
    fn without_mesh(name: &str) -> Track {
        let dir = std::env::temp_dir()
            .join(format!("racing-sim-env-{}", std::process::id()))
            .join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let src = crate::track::tracks_dir().join(name);
        for f in [&format!("{name}.yml"), "drivable_area.png", "starts.csv"] {
            std::fs::copy(src.join(f), dir.join(f)).unwrap();
        }
        Track::from_dir(&dir).unwrap()
    }

    fn episode(track: Track, walls: WallSource) -> Vec<Step> {
        let params = EnvParams {
            walls,
            ..EnvParams::default()
        };
        let mut env = RacingEnv::new(Arc::new(track), params, EpisodeMode::Train).unwrap();
        env.reset(Some(11));
        (0..150)
            .map(|k| {
                let step = env.step([0.7, 0.5 * (k as f32 * 0.07).sin()]).unwrap();
                if step.done() {
                    env.reset(None);
                }
                step
            })
            .collect()
    }

    #[test]
    fn raster_walls_drive_as_the_track_without_its_mesh() {
        let shipped = Track::load("austria").unwrap();
        let old = episode(without_mesh("austria"), WallSource::Mesh);
        assert_eq!(episode(shipped.clone(), WallSource::Raster), old);
        // The mesh walls are other walls: other scans from the first step on.
        assert_ne!(
            episode(shipped, WallSource::Mesh)[0].obs.scan,
            old[0].obs.scan
        );
    }

    #[test]
    fn walls_are_configured_in_snake_case() {
        let p: EnvParams = serde_json::from_str(r#"{"walls": "raster"}"#).unwrap();
        assert_eq!(p.walls, WallSource::Raster);
        let json = serde_json::to_value(EnvParams::default()).unwrap();
        assert_eq!(json["walls"], "mesh");
    }
}
