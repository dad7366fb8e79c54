//! Shared test fixtures: scratch directories, a ring track and a simple centreline follower.

#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::Arc;

use racing_sim::glam::Vec2;
use racing_sim::{Action, Obs, Policy, Track};

/// A unique scratch directory under the system temp dir.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "racing-sim-test-{tag}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The ring track of centreline radius `radius` and width `width`, driven counter-clockwise.
pub fn ring_track(radius: f32, width: f32) -> Arc<Track> {
    Arc::new(Track::ring(radius - 0.5 * width, radius + 0.5 * width, 0.05).unwrap())
}

/// Follows the centreline with a look-ahead point (uses the pose; for tests only).
pub struct CentrelineFollower {
    /// The track to follow.
    pub track: Arc<Track>,
    /// Target speed (m/s).
    pub speed: f32,
    /// Drive against the track direction.
    pub reverse: bool,
}

impl Policy for CentrelineFollower {
    fn name(&self) -> &str {
        "centreline_follower"
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let cl = &self.track.centreline;
        let p = obs.pose.position();
        let proj = cl.project(p, None);
        let ahead = if self.reverse { -1.2 } else { 1.2 };
        let target = cl.point_at(proj.s + ahead);
        let d: Vec2 = target - p;
        let mut err = d.y.atan2(d.x) - obs.pose.yaw;
        while err > std::f32::consts::PI {
            err -= std::f32::consts::TAU;
        }
        while err < -std::f32::consts::PI {
            err += std::f32::consts::TAU;
        }
        let motor = (0.5 * (self.speed - obs.velocity.speed())).clamp(-1.0, 1.0);
        [motor, (2.5 * err).clamp(-1.0, 1.0)]
    }
}
