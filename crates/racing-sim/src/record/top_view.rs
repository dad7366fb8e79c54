//! A PNG top view of the track with the driven line, coloured by speed.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use glam::Vec2;

use super::EpisodeLog;
use crate::track::Track;
use crate::SimError;

/// Rendering options.
#[derive(Clone, Debug, PartialEq)]
pub struct TopViewParams {
    /// Image scale (pixels per metre). Default 20 (the map's own 0.05 m/px).
    pub pixels_per_metre: f32,
    /// Border around the track (m). Default 1.
    pub margin: f32,
    /// Speed that maps to the hottest colour (m/s). Default 5.
    pub max_speed: f32,
}

impl Default for TopViewParams {
    fn default() -> Self {
        Self {
            pixels_per_metre: 20.0,
            margin: 1.0,
            max_speed: 5.0,
        }
    }
}

struct Canvas {
    width: usize,
    height: usize,
    min: Vec2,
    scale: f32,
    rgb: Vec<u8>,
}

impl Canvas {
    fn to_px(&self, p: Vec2) -> (f32, f32) {
        let q = (p - self.min) * self.scale;
        (q.x, self.height as f32 - 1.0 - q.y)
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn dot(&mut self, x: f32, y: f32, radius: i64, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                if dx * dx + dy * dy <= radius * radius {
                    self.put(cx + dx, cy + dy, c);
                }
            }
        }
    }

    fn line(&mut self, a: Vec2, b: Vec2, radius: i64, c: [u8; 3]) {
        let (ax, ay) = self.to_px(a);
        let (bx, by) = self.to_px(b);
        let n = ((bx - ax).abs().max((by - ay).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f32 / n as f32;
            self.dot(ax + t * (bx - ax), ay + t * (by - ay), radius, c);
        }
    }
}

/// A blue → green → red ramp for `t` in `[0, 1]`.
fn heat(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    let r = (2.0 * t - 1.0).clamp(0.0, 1.0);
    let g = 1.0 - (2.0 * t - 1.0).abs();
    let b = (1.0 - 2.0 * t).clamp(0.0, 1.0);
    [(255.0 * r) as u8, (255.0 * g) as u8, (255.0 * b) as u8]
}

/// Renders the track (drivable area light grey, walls black, centreline thin grey) and the
/// logged trajectory (coloured by speed; start green, a wall hit as a red dot) to a PNG.
pub fn render_top_view(
    path: &Path,
    track: &Track,
    log: &EpisodeLog,
    params: &TopViewParams,
) -> Result<(), SimError> {
    let err = |e: &dyn std::fmt::Display| SimError::Record {
        path: path.to_path_buf(),
        why: e.to_string(),
    };
    let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for p in track.walls.iter().flatten() {
        min = min.min(*p);
        max = max.max(*p);
    }
    if !min.is_finite() {
        return Err(err(&"the track has no walls to frame the picture"));
    }
    min -= Vec2::splat(params.margin);
    max += Vec2::splat(params.margin);
    let scale = params.pixels_per_metre;
    let width = ((max.x - min.x) * scale).ceil() as usize;
    let height = ((max.y - min.y) * scale).ceil() as usize;
    let mut canvas = Canvas {
        width,
        height,
        min,
        scale,
        rgb: vec![255; width * height * 3],
    };
    for y in 0..height {
        for x in 0..width {
            let world = min + Vec2::new(x as f32 + 0.5, (height - 1 - y) as f32 + 0.5) / scale;
            if track.drivable.is_drivable(world) {
                canvas.put(x as i64, y as i64, [225, 225, 225]);
            }
        }
    }
    let centre = &track.centreline.points;
    for k in 0..centre.len() {
        canvas.line(
            centre[k],
            centre[(k + 1) % centre.len()],
            0,
            [170, 170, 170],
        );
    }
    for wall in &track.walls {
        for k in 0..wall.len() {
            canvas.line(wall[k], wall[(k + 1) % wall.len()], 1, [0, 0, 0]);
        }
    }
    for pair in log.frames.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let colour = heat(b.speed / params.max_speed);
        canvas.line(a.pose.position(), b.pose.position(), 1, colour);
    }
    if let Some(first) = log.frames.first() {
        let (x, y) = canvas.to_px(first.pose.position());
        canvas.dot(x, y, 5, [0, 160, 0]);
    }
    for f in log.frames.iter().filter(|f| f.collision) {
        let (x, y) = canvas.to_px(f.pose.position());
        canvas.dot(x, y, 6, [220, 0, 0]);
    }

    let tmp = path.with_extension("png.tmp");
    let file = File::create(&tmp).map_err(|e| err(&e))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| err(&e))?;
    writer.write_image_data(&canvas.rgb).map_err(|e| err(&e))?;
    writer.finish().map_err(|e| err(&e))?;
    std::fs::rename(&tmp, path).map_err(|e| err(&e))
}
