//! User tracks from centreline CSVs in the f1tenth_racetracks format:
//! `# x_m,y_m,w_tr_right_m,w_tr_left_m`, one centreline point per line, the loop closing from the
//! last point back to the first; lines starting with `#` are comments.
//!
//! The walls are the centreline offset by the right and left widths along its normals; the
//! drivable raster is the area between them, filled at the requested resolution. Offsets do not
//! fold back on themselves as long as each width is smaller than the local radius of curvature,
//! which holds for the published tracks.

use std::path::Path;

use glam::Vec2;

use super::boundary::orient;
use super::centreline::tangents;
use super::grid_map::MAX_PIXELS;
use super::load::read_number_rows;
use super::{Centreline, GridMap, Pose, Track, TrackError, WallIndex};

/// Free margin around the walls in the rasterised map (m).
const MARGIN_M: f32 = 1.0;

impl Track {
    /// Builds a track from a centreline CSV (see the module docs); the raster has `resolution`
    /// metres per pixel. The start/finish line and the only grid start are at the first point,
    /// facing the second.
    ///
    /// Errors name the file: a malformed line or non-positive widths (with the line number), fewer
    /// than 3 points, or a loop whose last point is far from its first (not closed).
    pub fn from_centreline_csv(
        csv_path: impl AsRef<Path>,
        resolution: f32,
    ) -> Result<Track, TrackError> {
        let path = csv_path.as_ref();
        let rows = read_number_rows(path, 4, "x_m,y_m,w_tr_right_m,w_tr_left_m")?;
        let lines: Vec<usize> = rows.iter().map(|(line, _)| *line).collect();
        let mut pts: Vec<Vec2> = rows.iter().map(|(_, r)| Vec2::new(r[0], r[1])).collect();
        let mut w_right: Vec<f32> = rows.iter().map(|(_, r)| r[2]).collect();
        let mut w_left: Vec<f32> = rows.iter().map(|(_, r)| r[3]).collect();
        // Some files repeat the first point at the end to close the loop explicitly.
        if pts.len() > 3 && pts[0].distance(pts[pts.len() - 1]) < 1e-4 {
            pts.pop();
            w_right.pop();
            w_left.pop();
        }
        if pts.len() < 3 {
            return Err(TrackError::TooFewPoints {
                path: path.into(),
                found: pts.len(),
            });
        }
        if let Some(k) = (0..pts.len()).find(|&k| w_right[k] <= 0.0 || w_left[k] <= 0.0) {
            return Err(TrackError::Csv {
                path: path.into(),
                line: lines[k],
                message: format!(
                    "widths must be positive, got right {} left {}",
                    w_right[k], w_left[k]
                ),
            });
        }
        let n = pts.len();
        let mut gaps: Vec<f32> = (0..n - 1).map(|k| pts[k].distance(pts[k + 1])).collect();
        gaps.sort_by(f32::total_cmp);
        let median = gaps[gaps.len() / 2];
        let closing = pts[n - 1].distance(pts[0]);
        if closing > (5.0 * median).max(0.5) {
            return Err(TrackError::NotClosed {
                path: path.into(),
                message: format!("centreline not closed: last point is {closing:.2} m from the first (median spacing {median:.2} m)"),
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(TrackError::Invalid {
                path: path.into(),
                message: format!("raster resolution must be > 0, got {resolution}"),
            });
        }
        let normals: Vec<Vec2> = tangents(&pts).iter().map(|t| t.perp()).collect();
        let left: Vec<Vec2> = (0..n).map(|k| pts[k] + normals[k] * w_left[k]).collect();
        let right: Vec<Vec2> = (0..n).map(|k| pts[k] - normals[k] * w_right[k]).collect();
        let mut walls = vec![left, right];
        orient(&mut walls);
        let drivable = rasterise(&walls, resolution).map_err(|message| TrackError::Invalid {
            path: path.into(),
            message,
        })?;
        let yaw = (pts[1] - pts[0]).to_angle();
        let start = Pose {
            x: pts[0].x,
            y: pts[0].y,
            yaw,
        };
        if !drivable.is_drivable(start.position()) {
            return Err(TrackError::StartNotDrivable {
                path: path.into(),
                x: start.x,
                y: start.y,
            });
        }
        let wall_index = WallIndex::new(&walls);
        let centreline = Centreline::from_polyline(&pts, start.position(), &wall_index);
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Track {
            name,
            walls,
            drivable,
            centreline,
            grid_starts: vec![start],
            start,
            wall_index,
            raster: None,
        })
    }
}

/// Fills the area enclosed by the loops (even-odd rule, so the ring between two nested walls) on
/// a raster covering them plus [`MARGIN_M`]; refuses one of more than [`MAX_PIXELS`] pixels.
fn rasterise(loops: &[Vec<Vec2>], resolution: f32) -> Result<GridMap, String> {
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for p in loops.iter().flatten() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    lo -= Vec2::splat(MARGIN_M);
    hi += Vec2::splat(MARGIN_M);
    let (w, h) = (
        ((hi.x - lo.x) / resolution).ceil(),
        ((hi.y - lo.y) / resolution).ceil(),
    );
    // In f64: the product of two f32 sizes may overflow f32.
    if !(w.is_finite() && h.is_finite() && w as f64 * h as f64 <= MAX_PIXELS as f64) {
        return Err(format!(
            "the walls span {:.1} m x {:.1} m, more than {MAX_PIXELS} pixels at {resolution} m/px \
             (check the coordinates, or use a coarser resolution)",
            hi.x - lo.x,
            hi.y - lo.y
        ));
    }
    let (width, height) = (w as usize, h as usize);
    let mut map = GridMap::new(width, height, resolution, lo);
    let mut xs = Vec::new();
    for row in 0..height {
        let y = map.pixel_to_world(row, 0).y;
        xs.clear();
        for lp in loops {
            for k in 0..lp.len() {
                let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
                if (a.y <= y) != (b.y <= y) {
                    xs.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                }
            }
        }
        xs.sort_by(f32::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Pixels whose centres lie between the two crossings.
            let c0 = ((pair[0] - lo.x) / resolution - 0.5).ceil().max(0.0) as usize;
            let c1 = ((pair[1] - lo.x) / resolution - 0.5).floor();
            if c1 < 0.0 {
                continue;
            }
            for col in c0..=(c1 as usize).min(width - 1) {
                map.data[row * width + col] = 1;
            }
        }
    }
    Ok(map)
}
