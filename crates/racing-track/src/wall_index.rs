//! A bounding-volume hierarchy over the wall segments for ray casts and distance queries.

use glam::Vec2;
use parry2d::query::{PointQuery, Ray, RayCast};
use parry2d::shape::Polyline;

/// All wall loops of a track as one parry [`Polyline`] (with its BVH), for fast queries.
#[derive(Clone)]
pub struct WallIndex {
    shape: Option<Polyline>,
    n_segments: usize,
}

impl std::fmt::Debug for WallIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "WallIndex {{ {} segments }}", self.n_segments)
    }
}

impl WallIndex {
    /// Indexes closed loops (first point not repeated; each loop closes back to its first point).
    pub fn new(walls: &[Vec<Vec2>]) -> Self {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        for lp in walls.iter().filter(|l| l.len() >= 2) {
            let base = vertices.len() as u32;
            let n = lp.len() as u32;
            vertices.extend_from_slice(lp);
            indices.extend((0..n).map(|k| [base + k, base + (k + 1) % n]));
        }
        let n_segments = indices.len();
        let shape = (n_segments > 0).then(|| Polyline::new(vertices, Some(indices)));
        WallIndex { shape, n_segments }
    }

    /// The underlying polyline (all loops), if there are any walls: usable as a parry shape.
    pub fn polyline(&self) -> Option<&Polyline> {
        self.shape.as_ref()
    }

    /// Number of wall segments.
    pub fn n_segments(&self) -> usize {
        self.n_segments
    }

    /// Distance along the unit direction `dir` from `origin` to the first wall, if within `max`.
    pub fn ray_distance(&self, origin: Vec2, dir: Vec2, max: f32) -> Option<f32> {
        self.shape
            .as_ref()?
            .cast_local_ray(&Ray::new(origin, dir), max, false)
    }

    /// Distance from `p` to the nearest wall (`f32::INFINITY` when there are no walls).
    pub fn distance(&self, p: Vec2) -> f32 {
        match &self.shape {
            Some(s) => s.distance_to_local_point(p, false),
            None => f32::INFINITY,
        }
    }
}
