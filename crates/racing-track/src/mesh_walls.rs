//! Walls from racecar_gym's wall mesh (`meshes/Walls.obj`): the walls PyBullet's car hits and its
//! LiDAR sees, which are not the edge of `drivable_area.png` (on Austria they stand 8–10 cm
//! inside it).
//!
//! The walls are vertical prisms, so their horizontal section is the same at any height inside
//! them. The mesh is cut at [`WALL_SECTION_HEIGHT_M`]; each triangle that crosses the plane gives a
//! segment, the segments are chained into closed outlines by their end points (snapped within
//! [`MESH_POINT_QUANTUM_M`]), and collinear runs are merged within [`MESH_WALL_TOLERANCE_M`].
//!
//! The section holds outlines the car can never reach: the back faces of thick walls, the border
//! of the slab the track is cut out of (Columbia, Treitlstrasse). The walls kept are those around
//! the free region that holds the start line: the innermost outline around the start (the outer
//! wall) and the outlines directly inside it (the inner walls and obstacles). That choice, and
//! their orientation, comes from the outlines' nesting and signed areas alone. The raster is not
//! consulted: the mesh lies up to ~0.1 m inside its edge, so probing it beside a wall is not
//! reliable.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{DVec2, Vec2};

use super::boundary::{signed_area, simplify_closed};
use super::obj::{parse_obj, ObjMesh};
use super::TrackError;

/// Height of the horizontal cut through the wall mesh (m above racecar_gym's floor at z = 0).
///
/// Below the LiDAR's ~0.1–0.15 m would do as well, since the walls are vertical prisms: the
/// section is the same at any height inside them. 0.25 m lies well inside every shipped mesh:
/// Austria's, Columbia's and Treitlstrasse's walls span z = 0 … 1 m, Treitlstrasse v2's
/// z = −0.5 … 0.5 m, so mid-height of the first three (0.5 m) would cut the v2 walls' top face.
pub const WALL_SECTION_HEIGHT_M: f32 = 0.25;

/// Section end points closer than this (m) are one point: the same mesh edge seen from its two
/// triangles, or Blender's duplicated vertices. Far below the mesh's smallest edges (~1 cm).
pub const MESH_POINT_QUANTUM_M: f64 = 1e-4;

/// Largest distance (m) between a dropped section point and the merged walls: collinear runs of
/// the section become one segment within 1 mm.
pub const MESH_WALL_TOLERANCE_M: f32 = 0.001;

/// The walls a mesh gives around the start line.
#[derive(Clone, Debug)]
pub(crate) struct MeshWalls {
    /// The outer wall (counter-clockwise) first, then the walls inside it (clockwise): the free
    /// region of the start on the left of each.
    pub loops: Vec<Vec<Vec2>>,
}

impl MeshWalls {
    /// Whether `p` lies in the free region the walls enclose.
    pub fn contains(&self, p: Vec2) -> bool {
        match self.loops.split_first() {
            Some((outer, inner)) => {
                point_in_loop(p, outer) && !inner.iter().any(|l| point_in_loop(p, l))
            }
            None => false,
        }
    }
}

/// Reads the OBJ wall mesh at `path` and returns its walls around `start`.
pub(crate) fn load_mesh_walls(path: &Path, start: Vec2) -> Result<MeshWalls, TrackError> {
    let bytes = std::fs::read(path).map_err(|e| TrackError::io(path, e))?;
    let mesh = parse_obj(&String::from_utf8_lossy(&bytes), path)?;
    mesh_walls(&mesh, WALL_SECTION_HEIGHT_M as f64, start, path)
}

/// The walls of `mesh` cut at `height`, around `start`; `path` names the mesh in errors.
pub(crate) fn mesh_walls(
    mesh: &ObjMesh,
    height: f64,
    start: Vec2,
    path: &Path,
) -> Result<MeshWalls, TrackError> {
    let loops = section_outlines(mesh, height, path)?;
    let loops = around(loops, start).ok_or_else(|| TrackError::MeshWalls {
        path: path.into(),
        message: format!(
            "no wall outline at z = {height} m encloses the start line ({:.3}, {:.3}): the mesh \
             has no outer wall there, or is not in the track's map frame",
            start.x, start.y
        ),
    })?;
    Ok(MeshWalls { loops })
}

/// Every closed outline of the section of `mesh` at `height`, collinear runs merged, in no
/// particular orientation.
fn section_outlines(
    mesh: &ObjMesh,
    height: f64,
    path: &Path,
) -> Result<Vec<Vec<Vec2>>, TrackError> {
    let bad = |message: String| TrackError::MeshWalls {
        path: path.into(),
        message,
    };
    let segments = section(mesh, height);
    if segments.is_empty() {
        let (lo, hi) = mesh
            .vertices
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
                (a.0.min(v.z), a.1.max(v.z))
            });
        let span = if lo <= hi {
            format!("the mesh spans z = {lo:.3} … {hi:.3} m")
        } else {
            "the mesh has no faces".into()
        };
        return Err(bad(format!(
            "no wall face crosses the height z = {height} m ({span})"
        )));
    }
    let outlines = chain(&segments, height).map_err(bad)?;
    Ok(outlines.iter().map(|o| merge_collinear(o)).collect())
}

/// The segments where the triangles cross the plane `z = height`. A vertex on the plane counts
/// as above it, so a triangle touching the plane with one vertex gives no segment and the
/// section stays closed where it runs through vertices.
fn section(mesh: &ObjMesh, height: f64) -> Vec<[DVec2; 2]> {
    let mut out = Vec::new();
    for tri in &mesh.triangles {
        let p = tri.map(|i| mesh.vertices[i as usize]);
        let above = p.map(|v| v.z >= height);
        if above.iter().all(|&a| a) || !above.iter().any(|&a| a) {
            continue;
        }
        // One vertex lies on one side and two on the other: exactly two edges cross.
        let mut cut = [DVec2::ZERO; 2];
        let mut n = 0;
        for k in 0..3 {
            if above[k] != above[(k + 1) % 3] && n < 2 {
                cut[n] = crossing(p[k], p[(k + 1) % 3], height);
                n += 1;
            }
        }
        out.push(cut);
    }
    out
}

/// Where the edge `a`–`b` crosses `z = height`, computed from the edge's end points in a fixed
/// order so that both triangles of an edge give the same point bit for bit.
fn crossing(a: glam::DVec3, b: glam::DVec3, height: f64) -> DVec2 {
    let (a, b) = if b.to_array() < a.to_array() {
        (b, a)
    } else {
        (a, b)
    };
    let t = (height - a.z) / (b.z - a.z);
    DVec2::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y))
}

/// Points of the section, each within [`MESH_POINT_QUANTUM_M`] of its first occurrence merged.
#[derive(Default)]
struct Snap {
    cells: HashMap<(i64, i64), Vec<u32>>,
    points: Vec<DVec2>,
}

impl Snap {
    fn id(&mut self, p: DVec2) -> u32 {
        let q = MESH_POINT_QUANTUM_M;
        let cell = ((p.x / q).floor() as i64, (p.y / q).floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let key = (cell.0.saturating_add(dx), cell.1.saturating_add(dy));
                for &i in self.cells.get(&key).into_iter().flatten() {
                    if self.points[i as usize].distance(p) <= q {
                        return i;
                    }
                }
            }
        }
        let id = self.points.len() as u32;
        self.points.push(p);
        self.cells.entry(cell).or_default().push(id);
        id
    }
}

/// Chains section segments into closed outlines. A segment found twice (Blender writes
/// double-sided walls as two copies of each face, as in Austria's mesh) counts once; an end
/// point with one segment (an open outline) or more than two (a branch) is an error.
fn chain(segments: &[[DVec2; 2]], height: f64) -> Result<Vec<Vec<DVec2>>, String> {
    let mut snap = Snap::default();
    let mut seen = HashSet::new();
    let mut links: Vec<Vec<u32>> = Vec::new();
    for [a, b] in segments {
        let (i, j) = (snap.id(*a), snap.id(*b));
        links.resize(snap.points.len(), Vec::new());
        if i == j || !seen.insert((i.min(j), i.max(j))) {
            continue;
        }
        links[i as usize].push(j);
        links[j as usize].push(i);
    }
    let at = |i: usize| snap.points[i];
    for (i, l) in links.iter().enumerate() {
        let p = at(i);
        match l.len() {
            0 | 2 => {}
            1 => {
                return Err(format!(
                    "the wall section at z = {height} m is not closed: an outline ends at \
                     ({:.4}, {:.4}) (a hole in the mesh there?)",
                    p.x, p.y
                ))
            }
            n => {
                return Err(format!(
                    "the wall section at z = {height} m branches at ({:.4}, {:.4}): {n} wall \
                     faces meet there (wall blocks touching along an edge?)",
                    p.x, p.y
                ))
            }
        }
    }
    let mut visited = vec![false; links.len()];
    let mut outlines = Vec::new();
    for first in 0..links.len() {
        if visited[first] || links[first].is_empty() {
            continue;
        }
        let mut pts = Vec::new();
        let (mut prev, mut cur) = (u32::MAX, first as u32);
        // Every point has two links, so the walk returns to `first`; the bound is a safeguard.
        for _ in 0..links.len() {
            visited[cur as usize] = true;
            pts.push(at(cur as usize));
            let l = &links[cur as usize];
            let next = if l[0] != prev { l[0] } else { l[1] };
            prev = cur;
            cur = next;
            if cur as usize == first {
                break;
            }
        }
        outlines.push(pts);
    }
    Ok(outlines)
}

/// An outline with its collinear runs merged: Douglas–Peucker within [`MESH_WALL_TOLERANCE_M`],
/// started at the sharpest corner so that no mid-run point is kept as a split point.
fn merge_collinear(outline: &[DVec2]) -> Vec<Vec2> {
    let n = outline.len();
    let turn = |k: usize| {
        let (p, c, q) = (outline[(k + n - 1) % n], outline[k], outline[(k + 1) % n]);
        let (u, v) = ((c - p).normalize_or_zero(), (q - c).normalize_or_zero());
        1.0 - u.dot(v)
    };
    let corner = (0..n)
        .max_by(|&a, &b| turn(a).total_cmp(&turn(b)))
        .unwrap_or(0);
    let pts: Vec<Vec2> = (0..n)
        .map(|k| outline[(corner + k) % n].as_vec2())
        .collect();
    simplify_closed(&pts, MESH_WALL_TOLERANCE_M)
}

/// The loops bounding the free region of `start`: the innermost loop around it, counter-
/// clockwise, then the loops directly inside that one, clockwise. `None` if no loop encloses
/// `start`. Loops of a section never cross, so one vertex tells whether a loop lies inside another.
fn around(loops: Vec<Vec<Vec2>>, start: Vec2) -> Option<Vec<Vec<Vec2>>> {
    let area: Vec<f32> = loops.iter().map(|l| signed_area(l).abs()).collect();
    let outer = (0..loops.len())
        .filter(|&k| loops[k].len() >= 3 && point_in_loop(start, &loops[k]))
        .min_by(|&a, &b| area[a].total_cmp(&area[b]))?;
    let inside_outer: Vec<usize> = (0..loops.len())
        .filter(|&k| k != outer && loops[k].len() >= 3 && point_in_loop(loops[k][0], &loops[outer]))
        .collect();
    let direct: Vec<usize> = inside_outer
        .iter()
        .copied()
        .filter(|&k| {
            !inside_outer
                .iter()
                .any(|&m| m != k && point_in_loop(loops[k][0], &loops[m]))
        })
        .collect();
    let mut out = Vec::with_capacity(1 + direct.len());
    for (k, ccw) in std::iter::once((outer, true)).chain(direct.iter().map(|&k| (k, false))) {
        let mut l = loops[k].clone();
        if (signed_area(&l) > 0.0) != ccw {
            l.reverse();
        }
        out.push(l);
    }
    Some(out)
}

/// Even–odd point-in-polygon test (in f64, so that far-from-origin maps keep their digits).
fn point_in_loop(p: Vec2, lp: &[Vec2]) -> bool {
    let (px, py) = (p.x as f64, p.y as f64);
    let mut inside = false;
    for k in 0..lp.len() {
        let (a, b) = (lp[k].as_dvec2(), lp[(k + 1) % lp.len()].as_dvec2());
        if (a.y > py) != (b.y > py) {
            let x = a.x + (py - a.y) / (b.y - a.y) * (b.x - a.x);
            if x > px {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests;
