//! The reference path of the state-based controllers: the track's centreline with a speed
//! profile, a remembered projection (so that each step searches only near the last one), and the
//! look-ahead search shared by pure pursuit and vector pursuit.

use std::sync::Arc;

use racing_sim::glam::Vec2;
use racing_sim::track::{Centreline, Projection};
use racing_sim::{Pose, Track};

use super::speed_profile::{SpeedProfile, SpeedProfileParams};

/// The centreline of a track with its speed profile.
#[derive(Clone, Debug)]
pub struct ReferencePath {
    track: Arc<Track>,
    profile: SpeedProfile,
    hint: Option<usize>,
}

impl ReferencePath {
    /// The centreline of `track` with a speed profile built from `profile`.
    pub fn new(track: Arc<Track>, profile: &SpeedProfileParams) -> Self {
        let profile = SpeedProfile::new(&track.centreline, profile);
        Self {
            track,
            profile,
            hint: None,
        }
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// The centreline.
    pub fn centreline(&self) -> &Centreline {
        &self.track.centreline
    }

    /// The speed profile.
    pub fn profile(&self) -> &SpeedProfile {
        &self.profile
    }

    /// Forgets the last projection (a new episode may start anywhere).
    pub fn reset(&mut self) {
        self.hint = None;
    }

    /// Projects `p` onto the centreline, searching near the previous projection.
    pub fn project(&mut self, p: Vec2) -> Projection {
        let proj = self.track.centreline.project(p, self.hint);
        self.hint = Some(proj.index);
        proj
    }

    /// Target speed (m/s) at arc length `s` (m).
    pub fn speed_at(&self, s: f32) -> f32 {
        self.profile.at(s)
    }

    /// The first centreline point after `s0` (m) that lies `distance` (m) from `from`, and its
    /// arc length: the look-ahead point, found by marching along the path in 0.1 m steps and
    /// bisecting the step that crosses the circle.
    ///
    /// If no point within `distance + 3 m` of arc length is that far (the path curls around
    /// `from`), the point at `s0 + distance` is returned.
    pub fn lookahead(&self, from: Vec2, s0: f32, distance: f32) -> (f32, Vec2) {
        let c = &self.track.centreline;
        let step = 0.1;
        let far = |s: f32| c.point_at(s).distance(from) >= distance;
        let mut prev = s0;
        let mut s = s0;
        while s < s0 + distance + 3.0 {
            s += step;
            if far(s) {
                let (mut lo, mut hi) = (prev, s);
                for _ in 0..12 {
                    let mid = 0.5 * (lo + hi);
                    if far(mid) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return (c.wrap(hi), c.point_at(hi));
            }
            prev = s;
        }
        (c.wrap(s0 + distance), c.point_at(s0 + distance))
    }
}

/// The rear-axle centre of a car whose centre of gravity is at `pose`, `lr` (m) behind it.
pub fn rear_axle(pose: Pose, lr: f32) -> Vec2 {
    pose.position() - lr * Vec2::from_angle(pose.yaw)
}

/// `target` in the frame of a car at `origin` heading `yaw` (x forward, y left).
pub fn to_vehicle_frame(origin: Vec2, yaw: f32, target: Vec2) -> Vec2 {
    Vec2::from_angle(-yaw).rotate(target - origin)
}

/// Wraps an angle into `(-π, π]`.
pub fn wrap_angle(a: f32) -> f32 {
    let w = (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    if w <= -std::f32::consts::PI {
        w + std::f32::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_the_half_open_interval() {
        use std::f32::consts::PI;
        for (a, w) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (0.5 - 4.0 * PI, 0.5),
        ] {
            assert!((wrap_angle(a) - w).abs() < 1e-5, "{a} -> {}", wrap_angle(a));
        }
    }

    #[test]
    fn rear_axle_is_behind_the_centre_of_gravity() {
        let p = rear_axle(Pose::new(1.0, 2.0, std::f32::consts::FRAC_PI_2), 0.2);
        assert!((p - Vec2::new(1.0, 1.8)).length() < 1e-6);
        let local = to_vehicle_frame(
            Vec2::new(1.0, 1.8),
            std::f32::consts::FRAC_PI_2,
            Vec2::new(0.0, 2.8),
        );
        assert!((local - Vec2::new(1.0, 1.0)).length() < 1e-6, "{local}");
    }
}
