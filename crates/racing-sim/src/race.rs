//! Race logic: continuous progress along the centreline, robust lap counting, wrong-way detection.
//!
//! Progress is the arc length of the car's projection on the centreline divided by the track
//! length, measured from the start line (s = 0). The tracker unwraps it across the finish line, so
//! `laps + progress` is a continuous quantity: a lap counts when the unwrapped value passes the
//! next integer, wherever the car happens to be sampled (no finish column to land on), and driving
//! backwards over the line takes the lap away again.

use glam::Vec2;

use crate::track::Centreline;

/// Follows one car along the centreline.
#[derive(Clone, Debug)]
pub struct RaceTracker {
    hint: usize,
    last_s: f32,
    /// Unwrapped `laps + progress`.
    total: f32,
    /// Best unwrapped `laps + progress` so far (the paper's metric).
    best: f32,
    /// Completed laps (integer part of the best unwrapped progress, counted once each).
    laps: u32,
    lap_times: Vec<f32>,
    last_lap_time: f32,
}

/// What the tracker says after an update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RaceState {
    /// Position along the lap in `[0, 1)`.
    pub progress: f32,
    /// Completed laps.
    pub laps: u32,
    /// Unwrapped `laps + progress` now; decreases when driving backwards.
    pub lap_progress: f32,
    /// Maximum of `lap_progress` over the episode.
    pub best_lap_progress: f32,
    /// Whether a lap was completed in this update.
    pub lap_completed: bool,
}

impl RaceTracker {
    /// Starts tracking at `position`.
    pub fn new(centreline: &Centreline, position: Vec2) -> Self {
        let p = centreline.project(position, None);
        let progress = p.s / centreline.length;
        Self {
            hint: p.index,
            last_s: p.s,
            total: progress,
            best: progress,
            laps: 0,
            lap_times: Vec::new(),
            last_lap_time: 0.0,
        }
    }

    /// Updates with the car at `position` at episode time `time` (s).
    pub fn update(&mut self, centreline: &Centreline, position: Vec2, time: f32) -> RaceState {
        let length = centreline.length;
        let p = centreline.project(position, Some(self.hint));
        self.hint = p.index;
        let mut ds = p.s - self.last_s;
        // The shortest way round: a jump of more than half a lap is a crossing of the line.
        if ds > 0.5 * length {
            ds -= length;
        } else if ds < -0.5 * length {
            ds += length;
        }
        self.last_s = p.s;
        self.total += ds / length;
        self.best = self.best.max(self.total);
        let mut lap_completed = false;
        while self.best.floor() as i64 > self.laps as i64 {
            self.laps += 1;
            self.lap_times.push(time - self.last_lap_time);
            self.last_lap_time = time;
            lap_completed = true;
        }
        RaceState {
            progress: p.s / length,
            laps: self.laps,
            lap_progress: self.total,
            best_lap_progress: self.best,
            lap_completed,
        }
    }

    /// Durations of the completed laps (s). The first is measured from the start of the episode.
    pub fn lap_times(&self) -> &[f32] {
        &self.lap_times
    }

    /// Unwrapped `laps + progress` at the last update.
    pub fn lap_progress(&self) -> f32 {
        self.total
    }

    /// Index of the centreline segment the car was last projected on.
    pub fn segment(&self) -> usize {
        self.hint
    }
}

/// Whether a car moving with world velocity `velocity` drives against the track direction
/// `track_heading` (more than 90° off while faster than 0.5 m/s).
pub fn is_wrong_way(velocity: Vec2, track_heading: f32) -> bool {
    let (s, c) = track_heading.sin_cos();
    velocity.length() > 0.5 && velocity.dot(Vec2::new(c, s)) < 0.0
}
