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
//! A track folder with racecar_gym's wall mesh (`walls.obj`, or a package's `meshes/Walls.obj`)
//! takes its walls from the mesh instead, cut at [`WALL_SECTION_HEIGHT_M`] (see the
//! `mesh_walls` module): those are the walls racecar_gym's car hits and its LiDAR sees. The raster
//! walls stay available through [`Track::walls_for`] with [`WallSource::Raster`].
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
mod mesh_walls;
mod obj;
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
pub use mesh_walls::{MESH_POINT_QUANTUM_M, MESH_WALL_TOLERANCE_M, WALL_SECTION_HEIGHT_M};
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

/// Which walls the simulated car hits and its LiDAR sees. Serialised in snake_case (`mesh`,
/// `raster`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum WallSource {
    /// racecar_gym's wall mesh, the walls PyBullet collides with and casts against; on a track
    /// without a mesh (ROS maps, centreline CSVs, the ring) the same as [`WallSource::Raster`].
    #[default]
    Mesh,
    /// The contour of the drivable raster: the walls of this simulator before it read wall
    /// meshes, kept so that old runs replay as they were.
    Raster,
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
    ///
    /// These are the walls of [`WallSource::Mesh`], the default: the wall mesh's section where the
    /// track has a mesh, else the raster walls. [`Track::wall_index`] and the centreline's widths
    /// are measured against them.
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
    /// The raster walls with their index and a centreline measured against them, when
    /// [`Track::walls`] come from a mesh; `None` when they are the raster walls themselves.
    raster: Option<Box<RasterWalls>>,
}

/// What [`WallSource::Raster`] needs on a track with mesh walls to behave exactly as before mesh
/// walls existed: the walls, and the wall distances and widths that random starts test.
#[derive(Clone, Debug)]
struct RasterWalls {
    loops: Vec<Vec<Vec2>>,
    index: WallIndex,
    centreline: Centreline,
}

impl Track {
    /// Builds the geometry of a raster track: walls, centreline, widths.
    ///
    /// `source` names the file the raster came from, for errors; `mesh` is racecar_gym's wall
    /// mesh, whose section becomes [`Track::walls`] (the raster walls are kept for
    /// [`WallSource::Raster`]).
    pub(crate) fn from_grid(
        name: String,
        drivable: GridMap,
        start: Pose,
        grid_starts: Vec<Pose>,
        source: &Path,
        mesh: Option<&Path>,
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
        let raster_walls = boundary::extract_walls(&crop, boundary::WALL_TOLERANCE_M);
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
        let Some(mesh) = mesh else {
            let wall_index = WallIndex::new(&raster_walls);
            let centreline = Centreline::new(pts, &wall_index);
            return Ok(Track {
                name,
                walls: raster_walls,
                drivable,
                centreline,
                grid_starts,
                start,
                wall_index,
                raster: None,
            });
        };
        let walls = mesh_walls::load_mesh_walls(mesh, start.position())?;
        // A mesh that does not match the raster would put a start or the centreline (both from
        // the raster) inside a wall: refuse it rather than crash every episode.
        let mesh_error = |what: &str, p: Vec2| TrackError::MeshWalls {
            path: mesh.into(),
            message: format!(
                "{what} ({:.3}, {:.3}) lies outside the walls of the mesh: the mesh does not \
                 match {}",
                p.x,
                p.y,
                source.display()
            ),
        };
        if let Some(bad) = grid_starts.iter().find(|g| !walls.contains(g.position())) {
            return Err(mesh_error("the grid start", bad.position()));
        }
        if let Some(&bad) = pts.iter().find(|&&p| !walls.contains(p)) {
            return Err(mesh_error("the centreline point", bad));
        }
        let raster_index = WallIndex::new(&raster_walls);
        let raster = RasterWalls {
            centreline: Centreline::new(pts.clone(), &raster_index),
            loops: raster_walls,
            index: raster_index,
        };
        let wall_index = WallIndex::new(&walls.loops);
        let centreline = Centreline::new(pts, &wall_index);
        Ok(Track {
            name,
            walls: walls.loops,
            drivable,
            centreline,
            grid_starts,
            start,
            wall_index,
            raster: Some(Box::new(raster)),
        })
    }

    /// Whether [`Track::walls`] come from a wall mesh (else they are the raster walls).
    pub fn has_mesh_walls(&self) -> bool {
        self.raster.is_some()
    }

    /// The walls of `source`: [`Track::walls`] for [`WallSource::Mesh`]; for
    /// [`WallSource::Raster`] the raster walls (the same loops on a track without a mesh).
    pub fn walls_for(&self, source: WallSource) -> &[Vec<Vec2>] {
        match (source, &self.raster) {
            (WallSource::Raster, Some(r)) => &r.loops,
            _ => &self.walls,
        }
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
        self.random_start_for(WallSource::Mesh, rng)
    }

    /// [`Track::random_start`] measured against the walls of `source`: with
    /// [`WallSource::Raster`] the same draws as before the track had mesh walls.
    pub fn random_start_for(&self, source: WallSource, rng: &mut impl rand::Rng) -> Pose {
        let (walls, index, centreline) = match (source, &self.raster) {
            (WallSource::Raster, Some(r)) => (&r.loops, &r.index, &r.centreline),
            _ => (&self.walls, &self.wall_index, &self.centreline),
        };
        let map = &self.drivable;
        // Rejection sampling over the walls' bounding box (the map itself is mostly empty); on
        // the shipped tracks a few percent of the draws are accepted.
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in walls.iter().flatten() {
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
            let proj = centreline.project(p, None);
            let (l, r) = centreline.widths_at(proj.s);
            if index.distance(p) > 0.25 * (l + r) {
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
