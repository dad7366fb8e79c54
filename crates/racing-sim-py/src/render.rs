//! `render()` frames: a top view of the track with the car and its LiDAR returns, as RGB bytes.
//!
//! The track (drivable area grey, walls black, off-track white) is drawn once when the renderer
//! is built; a frame copies it and draws the car (a blue box of the car's length and width with
//! a yellow nose) and every fourth LiDAR return as a red dot.

use racing_sim::glam::Vec2;
use racing_sim::{Pose, Track};

const OFF_TRACK: [u8; 3] = [255, 255, 255];
const DRIVABLE: [u8; 3] = [205, 205, 205];
const WALL: [u8; 3] = [0, 0, 0];
const CAR: [u8; 3] = [30, 80, 220];
const NOSE: [u8; 3] = [250, 200, 0];
const RETURN: [u8; 3] = [220, 30, 30];

/// Draws frames of one track.
#[derive(Clone, Debug)]
pub struct TopView {
    width: usize,
    height: usize,
    /// World point at the bottom-left corner of the image (m).
    min: Vec2,
    /// Pixels per metre.
    scale: f32,
    background: Vec<u8>,
}

impl TopView {
    /// A renderer whose longer image side is about `max_side` pixels (at least 16).
    pub fn new(track: &Track, max_side: usize) -> TopView {
        let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in track.walls.iter().flatten() {
            min = min.min(*p);
            max = max.max(*p);
        }
        if !(min.x < max.x && min.y < max.y) {
            min = Vec2::ZERO;
            max = Vec2::ONE;
        }
        let margin = Vec2::splat(0.5);
        let (min, max) = (min - margin, max + margin);
        let size = max - min;
        let scale = max_side.max(16) as f32 / size.x.max(size.y);
        let width = (size.x * scale).ceil() as usize;
        let height = (size.y * scale).ceil() as usize;
        let mut view = TopView {
            width,
            height,
            min,
            scale,
            background: vec![0; width * height * 3],
        };
        for row in 0..height {
            for col in 0..width {
                let world = view.to_world(col as f32 + 0.5, row as f32 + 0.5);
                let c = if track.drivable.is_drivable(world) {
                    DRIVABLE
                } else {
                    OFF_TRACK
                };
                view.background[3 * (row * width + col)..][..3].copy_from_slice(&c);
            }
        }
        let mut bg = std::mem::take(&mut view.background);
        for wall in &track.walls {
            for k in 0..wall.len() {
                view.line(&mut bg, wall[k], wall[(k + 1) % wall.len()], WALL);
            }
        }
        view.background = bg;
        view
    }

    /// Image size `(height, width)` in pixels.
    pub fn shape(&self) -> (usize, usize) {
        (self.height, self.width)
    }

    fn to_world(&self, x: f32, y: f32) -> Vec2 {
        self.min + Vec2::new(x, self.height as f32 - y) / self.scale
    }

    fn to_px(&self, p: Vec2) -> Vec2 {
        let q = (p - self.min) * self.scale;
        Vec2::new(q.x, self.height as f32 - q.y)
    }

    fn put(&self, rgb: &mut [u8], x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn line(&self, rgb: &mut [u8], a: Vec2, b: Vec2, c: [u8; 3]) {
        let (pa, pb) = (self.to_px(a), self.to_px(b));
        let n = ((pb - pa).abs().max_element().ceil() as usize).max(1);
        for k in 0..=n {
            let p = pa.lerp(pb, k as f32 / n as f32);
            self.put(rgb, p.x.floor() as i64, p.y.floor() as i64, c);
        }
    }

    /// Draws the car at `pose` (`length` × `width` metres) and the returns of `scan` (ray `i` at
    /// `angle_min + i · angle_increment` from a sensor `lidar_offset` ahead of the pose) into
    /// `rgb` (`height · width · 3` bytes, row 0 at the top).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        rgb: &mut [u8],
        pose: Pose,
        car: (f32, f32),
        lidar_offset: f32,
        scan: &[f32],
        angle_min: f32,
        angle_increment: f32,
    ) {
        rgb.copy_from_slice(&self.background);
        let (s, c) = pose.yaw.sin_cos();
        let forward = Vec2::new(c, s);
        let left = Vec2::new(-s, c);
        let centre = pose.position();
        let sensor = centre + lidar_offset * forward;
        for (i, &r) in scan.iter().enumerate().step_by(4) {
            let a = pose.yaw + angle_min + i as f32 * angle_increment;
            let hit = self.to_px(sensor + r * Vec2::new(a.cos(), a.sin()));
            self.put(rgb, hit.x.floor() as i64, hit.y.floor() as i64, RETURN);
        }
        // The car's box, filled pixel by pixel over its bounding square.
        let (half_l, half_w) = (0.5 * car.0, 0.5 * car.1);
        let reach = (half_l.hypot(half_w) * self.scale).ceil() as i64 + 1;
        let p = self.to_px(centre);
        // The centre pixel always, so that a car smaller than a pixel still shows.
        self.put(rgb, p.x.floor() as i64, p.y.floor() as i64, CAR);
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (x, y) = (p.x.floor() as i64 + dx, p.y.floor() as i64 + dy);
                let d = self.to_world(x as f32 + 0.5, y as f32 + 0.5) - centre;
                let (along, across) = (d.dot(forward), d.dot(left));
                if along.abs() <= half_l && across.abs() <= half_w {
                    let colour = if along > 0.5 * half_l { NOSE } else { CAR };
                    self.put(rgb, x, y, colour);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_show_the_track_the_car_and_its_returns() {
        let track = Track::load("austria").unwrap();
        let view = TopView::new(&track, 400);
        let (h, w) = view.shape();
        assert!(h.max(w) >= 400 && h.max(w) <= 402, "{h} x {w}");
        let mut rgb = vec![0; h * w * 3];
        let pose = track.grid_starts[0];
        let scan = vec![2.0; 1080];
        view.draw(&mut rgb, pose, (0.5, 0.3), 0.25, &scan, -2.356, 0.00437);
        let count = |c: [u8; 3]| rgb.chunks(3).filter(|p| *p == c).count();
        assert!(count(DRIVABLE) > 1000 && count(WALL) > 100);
        assert!(count(CAR) >= 1, "car not drawn");
        assert!(count(RETURN) > 10, "returns not drawn");
        // The car sits where its pose is.
        let px = view.to_px(pose.position());
        let i = 3 * (px.y as usize * w + px.x as usize);
        assert!([CAR, NOSE].contains(&[rgb[i], rgb[i + 1], rgb[i + 2]]));
    }
}
