//! Tracks: drivable-area maps, wall polylines, the centreline with arc length, widths,
//! curvature and start poses.
//!
//! A [`Track`] comes from one of three sources:
//! - a shipped racecar_gym track, [`Track::load`]`("austria")` (see `tracks/README.md`);
//! - a user's F1TENTH/ROS map plus a start pose, [`Track::from_ros_map`];
//! - a user's centreline CSV in the f1tenth_racetracks format, [`Track::from_centreline_csv`].
//!
//! Command lines take any of them through one `--track` value: [`resolve_track`] (a name or a
//! path, see [`TrackSource`]).
//!
//! Tests and examples that need exact geometry build a [`Track::ring`] in memory.
//!
//! Raster tracks are turned into geometry in three steps: the walls are the marching-squares
//! contour of the drivable area simplified within [`boundary::WALL_TOLERANCE_M`]; the centreline
//! comes from a wavefront run from the start line, refined to the mid-line between the walls
//! (see the `wavefront` module); widths are rays along the centreline normals against the walls.
//!
//! ```no_run
//! use racing_track::Track;
//! let track = Track::load("austria")?;
//! let p = track.centreline.project(glam::Vec2::new(1.0, 0.2), None);
//! assert!(p.s < track.centreline.length);
//! # Ok::<(), racing_track::TrackError>(())
//! ```

pub mod boundary;
mod centreline;
mod csv;
mod edt;
mod error;
mod grid_map;
mod load;
mod ring;
mod ros_map;
mod source;
mod stats;
mod wall_index;
mod wavefront;

use std::path::Path;

use glam::Vec2;

pub use centreline::{Centreline, Projection, CURVATURE_WINDOW_M, SPACING_M};
pub use error::TrackError;
pub use grid_map::GridMap;
pub use load::tracks_dir;
pub use ring::RING_WALL_TOLERANCE_M;
pub use source::{parse_pose, resolve_track, TrackSource, CSV_RESOLUTION_M};
pub use stats::{PaperTrackRow, TrackStats, PAPER_TABLE4};
pub use wall_index::WallIndex;

/// A planar pose in the map frame: position in metres, yaw in radians (0 = +x, CCW positive).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    /// x position (m).
    pub x: f32,
    /// y position (m).
    pub y: f32,
    /// Heading (rad), counter-clockwise from +x.
    pub yaw: f32,
}

impl Pose {
    /// A pose from position and heading.
    pub fn new(x: f32, y: f32, yaw: f32) -> Self {
        Pose { x, y, yaw }
    }

    /// The position as a vector.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
}

/// A loaded track.
#[derive(Clone, Debug)]
pub struct Track {
    /// Track name (directory name for shipped tracks).
    pub name: String,
    /// Wall boundaries as closed polylines in metres (each `Vec` is one loop, first point not repeated).
    ///
    /// Loops are oriented with the drivable area on their left: the outer wall counter-clockwise,
    /// the inner wall (and any obstacle) clockwise.
    pub walls: Vec<Vec<Vec2>>,
    /// The drivable area raster.
    pub drivable: GridMap,
    /// The centreline.
    pub centreline: Centreline,
    /// Grid start poses (pole position first).
    pub grid_starts: Vec<Pose>,
    /// The start/finish line: the centreline's `s = 0` is the projection of this point, and the
    /// driving direction is its heading.
    pub start: Pose,
    /// A BVH over [`Track::walls`] for ray casts and wall distances.
    pub wall_index: WallIndex,
}

impl Track {
    /// Builds the geometry of a raster track: walls, centreline, widths.
    ///
    /// `source` names the file the raster came from, for errors.
    pub(crate) fn from_grid(
        name: String,
        drivable: GridMap,
        start: Pose,
        grid_starts: Vec<Pose>,
        source: &Path,
    ) -> Result<Track, TrackError> {
        if !drivable.is_drivable(start.position()) {
            return Err(TrackError::StartNotDrivable {
                path: source.into(),
                x: start.x,
                y: start.y,
            });
        }
        // All raster work runs on the track's bounding box; results are in world coordinates.
        let crop = drivable.crop_to_drivable(2);
        let walls = boundary::extract_walls(&crop, boundary::WALL_TOLERANCE_M);
        let wall_index = WallIndex::new(&walls);
        let (dist, closed) = wavefront::distance_from_start(&crop, start);
        if !closed {
            return Err(TrackError::NotClosed {
                path: source.into(),
                message: "the drivable area does not lead from the start line around back to it \
                          (no closed circuit through the start)"
                    .into(),
            });
        }
        let raw = wavefront::midline_points(&crop, start, &dist).map_err(|message| {
            TrackError::NotClosed {
                path: source.into(),
                message,
            }
        })?;
        if raw.len() < 3 {
            return Err(TrackError::TooFewPoints {
                path: source.into(),
                found: raw.len(),
            });
        }
        let pts = wavefront::finish_loop(&raw, start.position());
        let centreline = Centreline::new(pts, &wall_index);
        Ok(Track {
            name,
            walls,
            drivable,
            centreline,
            grid_starts,
            start,
            wall_index,
        })
    }

    /// Number of wall segments (all loops).
    pub fn n_wall_segments(&self) -> usize {
        self.walls.iter().map(|l| l.len()).sum()
    }

    /// Distance from `p` to the nearest wall (m).
    pub fn wall_distance(&self, p: Vec2) -> f32 {
        self.wall_index.distance(p)
    }

    /// A random start pose: a uniform drivable position whose distance to the nearest wall is more
    /// than half the local half-width, heading along the centreline at its projection.
    ///
    /// This is racecar_gym's rule for random starts (normalised distance to the nearest wall above
    /// 0.5), with the local half-width as the normaliser so that narrow sections are sampled too.
    pub fn random_start(&self, rng: &mut impl rand::Rng) -> Pose {
        let map = &self.drivable;
        // Rejection sampling over the walls' bounding box (the map itself is mostly empty); on
        // the shipped tracks a few percent of the draws are accepted.
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in self.walls.iter().flatten() {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if !(lo.x < hi.x && lo.y < hi.y) {
            lo = map.origin;
            hi = lo + Vec2::new(map.width as f32, map.height as f32) * map.resolution;
        }
        let size = hi - lo;
        for _ in 0..1_000_000 {
            let p = lo + Vec2::new(rng.random::<f32>(), rng.random::<f32>()) * size;
            if !map.is_drivable(p) {
                continue;
            }
            let proj = self.centreline.project(p, None);
            let (l, r) = self.centreline.widths_at(proj.s);
            if self.wall_distance(p) > 0.25 * (l + r) {
                return Pose {
                    x: p.x,
                    y: p.y,
                    yaw: proj.heading,
                };
            }
        }
        // Unreachable on any track with a drivable centreline; fall back to the pole position.
        self.grid_starts.first().copied().unwrap_or(self.start)
    }
}
