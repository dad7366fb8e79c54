//! The fast caster: each wall segment is rasterised into the angular range buffer.
//!
//! For a sensor at `c` and a segment `a → b` seen counter-clockwise from it (`ra = a − c`,
//! `rb = b − c`, `cr = ra × rb > 0`), every ray direction `d` between `ra` and `rb` meets the
//! segment at `t = cr / (d × (rb − ra))`. So a scan is: find the rays each segment covers (from the
//! angles of its end points, one `atan2` per vertex) and keep the minimum `t` per ray — a tight,
//! vectorisable loop with no per-ray search structure. Segments farther than the maximum range are
//! skipped; with the drivable side known, segments whose back faces the sensor are skipped too
//! (from inside the track a ray always meets a wall on its drivable side first).
//!
//! Which rays a segment covers comes from its end points' directions without any trigonometry:
//! the *pseudo-angle* `q(x, y) = sign(y) · (1 − x / (|x| + |y|))` increases monotonically with
//! the true angle, the rays' pseudo-angles are fixed in the sensor frame, and a table over
//! `q ∈ [−2, 2]` finer than the ray spacing turns a vertex's `q` into "the number of rays before
//! it" with at most one comparison (for the default 1080 rays). The result is exact up to f32 rounding of `q` (a ray within
//! ~1e-7 of a vertex direction may go to the neighbouring segment, which shares the vertex).
//!
//! Internally the rays are kept in counter-clockwise order (what the table needs); layouts that
//! number them otherwise (racecar_gym's, clockwise from the left) are written out through a
//! permutation at the end. racecar_gym's `icra22` rays start `range_min` from the sensor: a hit
//! nearer along the ray is ignored, and since the ray then continues inside the wall, where the
//! next wall it meets shows its back, back faces must be cast too — but only when some front face
//! lies within `range_min` of the sensor (otherwise no ray's first hit is that near and the cut
//! changes nothing), which is rare enough to pay for with a second, two-sided pass.

use glam::Vec2;

use super::LidarParams;
use crate::track::{GridMap, Track, WallSource};

/// Margin (m²) of the vectorised orientation pre-test: far above its f32 rounding error on a
/// 100 m map (~1e-4), far below the cross product of any segment the sensor really faces.
const ORIENTATION_SLACK: f32 = 1e-2;

/// Reusable per-scan buffers, owned by the caller so that scans allocate nothing.
#[derive(Clone, Debug, Default)]
pub struct CastScratch {
    dir_x: Vec<f32>,
    dir_y: Vec<f32>,
    cross: Vec<f32>,
    vertex_rays_before: Vec<i32>,
    /// Ranges in internal (counter-clockwise) order, for layouts that number the rays otherwise.
    ccw_ranges: Vec<f32>,
}

/// Bins of the pseudo-angle lookup table over `[−2, 2]`: 1e-3 wide, below the smallest ray spacing
/// in pseudo-angle (≥ 2.2e-3 for 1080 rays over 270°), so a bin holds at most one ray boundary
/// for the default scan.
const PSEUDO_ANGLE_BINS: usize = 4096;

/// Monotone stand-in for `atan2(y, x)`: `(−2, 2]`, 0 straight ahead, increasing counter-clockwise.
#[inline(always)]
fn pseudo_angle(x: f32, y: f32) -> f32 {
    let l1 = x.abs() + y.abs();
    let p = if l1 > 0.0 { 1.0 - x / l1 } else { 0.0 };
    if y < 0.0 {
        -p
    } else {
        p
    }
}

/// Wall segments prepared for fast scans.
#[derive(Clone, Debug)]
pub struct SegmentCaster {
    params: LidarParams,
    vertices: Vec<Vec2>,
    /// Segment end-point indices, oriented so that the drivable side is on the left of `a → b`.
    segments: Vec<[u32; 2]>,
    /// Whether a segment's drivable side is unknown (it is then tested from both sides).
    two_sided: Vec<bool>,
    /// Per segment, structure of arrays: the start point `a`, the edge `e = b − a` and `a × b`,
    /// so that the orientation test `(a − c) × (b − c) = a × b − c × e` of every segment is one
    /// vectorised pass that touches no vertex.
    start_x: Vec<f32>,
    start_y: Vec<f32>,
    edge_x: Vec<f32>,
    edge_y: Vec<f32>,
    start_cross_end: Vec<f32>,
    local_dir_x: Vec<f32>,
    local_dir_y: Vec<f32>,
    /// Pseudo-angle of each ray in the sensor frame (increasing).
    ray_pseudo: Vec<f32>,
    /// `rays_before_bin[b]`: number of rays whose pseudo-angle is below the start of bin `b`.
    rays_before_bin: Vec<i32>,
    /// `layout_index[j]`: the layout's index of internal ray `j`; `None` where they coincide and
    /// nothing is added (the ROS layout), so that its scans are written in place.
    layout_index: Option<Vec<u32>>,
    /// Hits nearer than this along a ray (m) are ignored (`range_min` in racecar_gym's `icra22`).
    near: f32,
    /// Farthest hit distance from the sensor (m), reported by rays that hit nothing.
    far: f32,
    /// Added to every range at the end (m): racecar_gym `master`'s extra `range_min`.
    shift: f32,
}

impl SegmentCaster {
    /// Prepares the closed wall loops. With `drivable`, each segment is oriented so that back
    /// faces can be culled; without it every segment is two-sided (slower, same result).
    pub fn new(params: LidarParams, walls: &[Vec<Vec2>], drivable: Option<&GridMap>) -> Self {
        Self::build(params, walls, |a, b| {
            drivable.map(|map| drivable_side(map, a, b)).unwrap_or(0)
        })
    }

    /// Prepares closed wall loops whose orientation is known to put the free side on the left of
    /// every segment (as `Track::walls` are built), culling back faces by that orientation alone.
    ///
    /// For walls that do not follow the raster's edge (racecar_gym's wall meshes stand up to
    /// ~0.1 m off it), where probing the raster beside a segment cannot tell the sides apart.
    pub fn from_oriented_loops(params: LidarParams, walls: &[Vec<Vec2>]) -> Self {
        Self::build(params, walls, |_, _| 1)
    }

    /// The caster for `track`'s `walls` ([`Track::walls_for`]): mesh walls are culled by their
    /// loops' own orientation (they stand off the raster's edge, where probing the raster cannot
    /// tell their sides apart), raster walls by the raster probe, which gives the scans of the
    /// simulator before mesh walls bit for bit.
    pub fn for_track(params: LidarParams, track: &Track, walls: WallSource) -> Self {
        let loops = track.walls_for(walls);
        if walls == WallSource::Mesh && track.has_mesh_walls() {
            Self::from_oriented_loops(params, loops)
        } else {
            Self::new(params, loops, Some(&track.drivable))
        }
    }

    /// Prepares the loops; `side(a, b)` is +1 if the free side is on the left of `a → b`, −1 if
    /// on the right, 0 if unknown (two-sided).
    fn build(params: LidarParams, walls: &[Vec<Vec2>], side: impl Fn(Vec2, Vec2) -> i8) -> Self {
        let mut vertices = Vec::new();
        let mut segments = Vec::new();
        let mut two_sided = Vec::new();
        for wall in walls.iter().filter(|w| w.len() >= 2) {
            let base = vertices.len() as u32;
            vertices.extend_from_slice(wall);
            let n = wall.len() as u32;
            for k in 0..n {
                let (i, j) = (base + k, base + (k + 1) % n);
                let (a, b) = (vertices[i as usize], vertices[j as usize]);
                if a == b {
                    continue;
                }
                let side = side(a, b);
                match side {
                    s if s > 0 => segments.push([i, j]),
                    s if s < 0 => segments.push([j, i]),
                    _ => segments.push([i, j]),
                }
                two_sided.push(side == 0);
            }
        }
        let seg_point = |k: usize, end: usize| vertices[segments[k][end] as usize];
        let count = segments.len();
        let start_x = (0..count).map(|k| seg_point(k, 0).x).collect();
        let start_y = (0..count).map(|k| seg_point(k, 0).y).collect();
        let edge_x = (0..count)
            .map(|k| (seg_point(k, 1) - seg_point(k, 0)).x)
            .collect();
        let edge_y = (0..count)
            .map(|k| (seg_point(k, 1) - seg_point(k, 0)).y)
            .collect();
        let start_cross_end = (0..count)
            .map(|k| seg_point(k, 0).perp_dot(seg_point(k, 1)))
            .collect();
        let layout_dir: Vec<(f32, f32)> = (0..params.n_rays)
            .map(|i| {
                let (s, c) = params.ray_angle(i).sin_cos();
                (c, s)
            })
            .collect();
        let layout_pseudo: Vec<f32> = layout_dir
            .iter()
            .map(|&(c, s)| pseudo_angle(c, s))
            .collect();
        // Counter-clockwise order; the layout's own where it already is (the sort is stable).
        let mut order: Vec<usize> = (0..params.n_rays).collect();
        order.sort_by(|&i, &j| layout_pseudo[i].total_cmp(&layout_pseudo[j]));
        let (local_dir_x, local_dir_y) = order.iter().map(|&i| layout_dir[i]).unzip();
        let ray_pseudo: Vec<f32> = order.iter().map(|&i| layout_pseudo[i]).collect();
        let rays_before_bin = (0..=PSEUDO_ANGLE_BINS)
            .map(|b| {
                let start = -2.0 + 4.0 * b as f32 / PSEUDO_ANGLE_BINS as f32;
                ray_pseudo.partition_point(|&q| q < start) as i32
            })
            .collect();
        let near = params.cast_start();
        let far = near + params.range_max;
        let shift = params.range_offset() - near;
        let in_place = shift == 0.0 && order.iter().enumerate().all(|(j, &i)| i == j);
        let layout_index = (!in_place).then(|| order.iter().map(|&i| i as u32).collect());
        Self {
            params,
            vertices,
            segments,
            two_sided,
            start_x,
            start_y,
            edge_x,
            edge_y,
            start_cross_end,
            local_dir_x,
            local_dir_y,
            ray_pseudo,
            rays_before_bin,
            layout_index,
            near,
            far,
            shift,
        }
    }

    /// The LiDAR parameters.
    pub fn params(&self) -> &LidarParams {
        &self.params
    }

    /// Number of rays whose direction lies before the sensor-frame direction `(x, y)`.
    #[inline(always)]
    fn rays_before(&self, x: f32, y: f32) -> i32 {
        let q = pseudo_angle(x, y);
        let bin_scale = PSEUDO_ANGLE_BINS as f32 / 4.0;
        let bin = (((q + 2.0) * bin_scale) as usize).min(PSEUDO_ANGLE_BINS - 1);
        let mut count = self.rays_before_bin[bin];
        // With the default 1080 rays a bin holds at most one ray, so this runs at most once; denser
        // scans (a configurable `n_rays`) stay exact at the cost of a few more steps.
        while (count as usize) < self.ray_pseudo.len() && self.ray_pseudo[count as usize] < q {
            count += 1;
        }
        count
    }

    /// Number of segments whose drivable side is unknown (tested from both sides).
    pub fn n_two_sided(&self) -> usize {
        self.two_sided.iter().filter(|&&t| t).count()
    }

    /// Number of wall segments.
    pub fn n_segments(&self) -> usize {
        self.segments.len()
    }

    /// Exact ranges (no noise) from a sensor at `origin` heading `yaw`, written to `out`
    /// (`n_rays` values, in the layout's order); rays that hit nothing report
    /// [`LidarParams::no_hit_range`] (`range_max` in the ROS layout).
    ///
    /// # Panics
    /// If `out.len() != n_rays`.
    pub fn scan(&self, origin: Vec2, yaw: f32, out: &mut [f32], scratch: &mut CastScratch) {
        assert_eq!(out.len(), self.params.n_rays, "scan buffer length");
        let Some(layout_index) = &self.layout_index else {
            self.scan_ccw(origin, yaw, out, scratch);
            return;
        };
        let mut ccw = std::mem::take(&mut scratch.ccw_ranges);
        ccw.resize(out.len(), 0.0);
        self.scan_ccw(origin, yaw, &mut ccw, scratch);
        for (&r, &i) in ccw.iter().zip(layout_index) {
            out[i as usize] = r + self.shift;
        }
        scratch.ccw_ranges = ccw;
    }

    /// [`Self::scan`] in internal (counter-clockwise) order.
    fn scan_ccw(&self, origin: Vec2, yaw: f32, out: &mut [f32], scratch: &mut CastScratch) {
        if self.near > 0.0 {
            if !self.cast::<true, true>(origin, yaw, out, scratch) {
                self.cast::<true, false>(origin, yaw, out, scratch);
            }
        } else {
            self.cast::<false, true>(origin, yaw, out, scratch);
        }
    }

    /// One pass over the segments. `NEAR_CUT` ignores hits nearer than `near`; `CULL` skips back
    /// faces. With both, it gives up (returns `false`, `out` unfinished) as soon as a segment it
    /// casts lies within `near` of the sensor: the caller then casts again without culling.
    /// `NEAR_CUT = false, CULL = true` is the ROS scan, kept free of the checks the others need;
    /// not inlined, as each instance compiles as the one function `scan` was (inlined together
    /// they made the ROS scan ~10 % slower).
    #[inline(never)]
    fn cast<const NEAR_CUT: bool, const CULL: bool>(
        &self,
        origin: Vec2,
        yaw: f32,
        out: &mut [f32],
        scratch: &mut CastScratch,
    ) -> bool {
        let n = self.params.n_rays;
        out.fill(self.far);
        let (sin_yaw, cos_yaw) = yaw.sin_cos();

        scratch.dir_x.resize(n, 0.0);
        scratch.dir_y.resize(n, 0.0);
        for i in 0..n {
            let (lx, ly) = (self.local_dir_x[i], self.local_dir_y[i]);
            scratch.dir_x[i] = cos_yaw * lx - sin_yaw * ly;
            scratch.dir_y[i] = sin_yaw * lx + cos_yaw * ly;
        }

        // Orientation of every segment as seen from the sensor, in one vectorisable pass.
        let (cx, cy) = (origin.x, origin.y);
        if CULL {
            scratch.cross.clear();
            scratch.cross.extend(
                self.start_cross_end
                    .iter()
                    .zip(&self.edge_x)
                    .zip(&self.edge_y)
                    .map(|((&axb, &ex), &ey)| axb - (cx * ey - cy * ex)),
            );
        }

        // The number of rays before each vertex's direction is computed lazily: back-facing and
        // out-of-range segments (most of them) never need it.
        scratch.vertex_rays_before.clear();
        scratch.vertex_rays_before.resize(self.vertices.len(), -1);
        let rays_before = |cache: &mut [i32], i: usize, rel: Vec2| {
            if cache[i] < 0 {
                let local_x = cos_yaw * rel.x + sin_yaw * rel.y;
                let local_y = -sin_yaw * rel.x + cos_yaw * rel.y;
                cache[i] = self.rays_before(local_x, local_y);
            }
            cache[i]
        };

        let range_sq = self.far * self.far;
        let near_sq = self.near * self.near;
        for (k, seg) in self.segments.iter().enumerate() {
            // The pass above cancels digits (a × b is large far from the origin), so it only
            // rejects clear back faces; the exact test follows for the rest.
            if CULL && scratch.cross[k] < -ORIENTATION_SLACK && !self.two_sided[k] {
                continue;
            }
            let two_sided = !CULL || self.two_sided[k];
            let (mut ia, mut ib) = (seg[0] as usize, seg[1] as usize);
            let mut ra = Vec2::new(self.start_x[k] - cx, self.start_y[k] - cy);
            let mut rb = ra + Vec2::new(self.edge_x[k], self.edge_y[k]);
            let mut cross = ra.perp_dot(rb);
            if cross <= 0.0 && !(two_sided && cross < 0.0) {
                continue;
            }
            if cross < 0.0 {
                std::mem::swap(&mut ia, &mut ib);
                std::mem::swap(&mut ra, &mut rb);
                cross = -cross;
            }
            let edge = rb - ra;
            let along = (-ra.dot(edge) / edge.length_squared()).clamp(0.0, 1.0);
            let dist_sq = (ra + along * edge).length_squared();
            if dist_sq > range_sq {
                continue;
            }
            if NEAR_CUT && CULL && dist_sq < near_sq {
                return false;
            }
            // Rays from `first` to `end - 1` lie between the directions of a and b.
            let first = rays_before(&mut scratch.vertex_rays_before, ia, ra) as usize;
            let end = rays_before(&mut scratch.vertex_rays_before, ib, rb) as usize;
            let (dir_x, dir_y) = (&scratch.dir_x, &scratch.dir_y);
            let near = self.near;
            if end >= first {
                fill_rays::<NEAR_CUT>(out, dir_x, dir_y, first, end, cross, edge, near);
            } else {
                // The segment spans the direction straight behind the sensor.
                fill_rays::<NEAR_CUT>(out, dir_x, dir_y, first, n, cross, edge, near);
                fill_rays::<NEAR_CUT>(out, dir_x, dir_y, 0, end, cross, edge, near);
            }
        }
        true
    }
}

/// Lowers the ranges of rays `lo..hi` to their hit distance `cross / (d × edge)` on one
/// segment; with `NEAR_CUT`, hits nearer than `near` do not count.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn fill_rays<const NEAR_CUT: bool>(
    out: &mut [f32],
    dir_x: &[f32],
    dir_y: &[f32],
    lo: usize,
    hi: usize,
    cross: f32,
    edge: Vec2,
    near: f32,
) {
    if lo >= hi {
        return;
    }
    let (ex, ey) = (edge.x, edge.y);
    for ((o, &dx), &dy) in out[lo..hi]
        .iter_mut()
        .zip(&dir_x[lo..hi])
        .zip(&dir_y[lo..hi])
    {
        let den = dx * ey - dy * ex;
        let mut t = if den > 0.0 {
            cross / den
        } else {
            f32::INFINITY
        };
        if NEAR_CUT && t < near {
            t = f32::INFINITY;
        }
        *o = o.min(t);
    }
}

/// +1 if the drivable area lies on the left of `a → b`, −1 if on the right, 0 if unclear.
///
/// Votes over probes at several places along the segment and two distances from it (one and two
/// pixels), since a simplified segment deviates from the raster boundary by up to its tolerance.
fn drivable_side(map: &GridMap, a: Vec2, b: Vec2) -> i8 {
    let normal = (b - a).perp().normalize_or_zero();
    let mut votes = 0i32;
    for t in [0.2f32, 0.5, 0.8] {
        let p = a.lerp(b, t);
        for d in [1.0f32, 2.0] {
            let off = normal * (d * map.resolution);
            match (map.is_drivable(p + off), map.is_drivable(p - off)) {
                (true, false) => votes += 1,
                (false, true) => votes -= 1,
                _ => {}
            }
        }
    }
    // Only a clear majority orients the segment; anything else stays two-sided (always correct).
    match votes {
        v if v >= 4 => 1,
        v if v <= -4 => -1,
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_angle_increases_with_the_true_angle() {
        let mut last = f32::NEG_INFINITY;
        for k in 0..20_000 {
            let a =
                -std::f32::consts::PI + 1e-4 + k as f32 * (std::f32::consts::TAU - 2e-4) / 20_000.0;
            let q = pseudo_angle(a.cos(), a.sin());
            assert!(q > last, "not monotone at {a}");
            last = q;
        }
    }

    #[test]
    fn the_lookup_table_counts_the_rays_before_a_direction() {
        for n_rays in [1080, 20_000] {
            rays_before_matches_brute_force(LidarParams {
                n_rays,
                ..LidarParams::default()
            });
        }
        // racecar_gym's rays, clockwise from the left, are counted in angle order.
        rays_before_matches_brute_force(LidarParams::racecar_gym());
    }

    #[test]
    fn ros_rays_are_cast_in_place_and_racecar_gym_rays_reversed() {
        let ros = SegmentCaster::new(LidarParams::default(), &[], None);
        assert!(ros.layout_index.is_none());
        let gym = SegmentCaster::new(LidarParams::racecar_gym(), &[], None);
        let reversed: Vec<u32> = (0..1080).rev().collect();
        assert_eq!(gym.layout_index.as_deref(), Some(&reversed[..]));
    }

    fn rays_before_matches_brute_force(params: LidarParams) {
        let caster = SegmentCaster::new(params.clone(), &[], None);
        for k in 0..5000 {
            let a = -3.1 + k as f32 * 6.2 / 5000.0;
            let count = caster.rays_before(a.cos(), a.sin());
            let exact = (0..params.n_rays)
                .filter(|&i| params.ray_angle(i) < a)
                .count();
            // Only a ray within float rounding of the direction may be counted differently.
            let near = (0..params.n_rays).any(|i| (params.ray_angle(i) - a).abs() < 1e-5);
            assert!(count as usize == exact || near, "{a}: {count} vs {exact}");
        }
    }
}
