//! Shared test fixtures: scratch directories, a ring track and a centreline follower.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use racing_sim::{Action, Obs, Policy, Track};

/// A fresh, empty scratch directory under the system temp dir, unique per call.
pub fn scratch_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "eval-test-{tag}-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The ring track of centreline radius `radius` and width `width`, driven counter-clockwise.
pub fn ring_track(radius: f32, width: f32) -> Arc<Track> {
    Arc::new(Track::ring(radius - 0.5 * width, radius + 0.5 * width, 0.05).unwrap())
}

/// Follows the centreline through a look-ahead point at a target speed (reads the pose).
pub struct Follower {
    /// The track to follow.
    pub track: Arc<Track>,
    /// Target speed (m/s).
    pub speed: f32,
    /// Episodes started (counts `reset` calls).
    pub resets: usize,
}

impl Policy for Follower {
    fn name(&self) -> &str {
        "follower"
    }

    fn reset(&mut self) {
        self.resets += 1;
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let cl = &self.track.centreline;
        let p = obs.pose.position();
        let target = cl.point_at(cl.project(p, None).s + 1.2);
        let d = target - p;
        let err = (d.y.atan2(d.x) - obs.pose.yaw + std::f32::consts::PI)
            .rem_euclid(std::f32::consts::TAU)
            - std::f32::consts::PI;
        let motor = (0.5 * (self.speed - obs.velocity.speed())).clamp(-1.0, 1.0);
        [motor, (2.5 * err).clamp(-1.0, 1.0)]
    }
}
