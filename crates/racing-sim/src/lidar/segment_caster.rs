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

use glam::Vec2;

use super::LidarParams;
use crate::track::GridMap;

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
}

impl SegmentCaster {
    /// Prepares the closed wall loops. With `drivable`, each segment is oriented so that back
    /// faces can be culled; without it every segment is two-sided (slower, same result).
    pub fn new(params: LidarParams, walls: &[Vec<Vec2>], drivable: Option<&GridMap>) -> Self {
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
                let side = drivable.map(|map| drivable_side(map, a, b)).unwrap_or(0);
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
        let (local_dir_x, local_dir_y) = (0..params.n_rays)
            .map(|i| {
                let (s, c) = params.ray_angle(i).sin_cos();
                (c, s)
            })
            .unzip();
        let ray_pseudo: Vec<f32> = (0..params.n_rays)
            .map(|i| {
                let (s, c) = params.ray_angle(i).sin_cos();
                pseudo_angle(c, s)
            })
            .collect();
        let rays_before_bin = (0..=PSEUDO_ANGLE_BINS)
            .map(|b| {
                let start = -2.0 + 4.0 * b as f32 / PSEUDO_ANGLE_BINS as f32;
                ray_pseudo.partition_point(|&q| q < start) as i32
            })
            .collect();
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
    /// (`n_rays` values); rays that hit nothing within `range_max` report `range_max`.
    ///
    /// # Panics
    /// If `out.len() != n_rays`.
    pub fn scan(&self, origin: Vec2, yaw: f32, out: &mut [f32], scratch: &mut CastScratch) {
        let p = &self.params;
        let n = p.n_rays;
        assert_eq!(out.len(), n, "scan buffer length");
        out.fill(p.range_max);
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
        scratch.cross.clear();
        scratch.cross.extend(
            self.start_cross_end
                .iter()
                .zip(&self.edge_x)
                .zip(&self.edge_y)
                .map(|((&axb, &ex), &ey)| axb - (cx * ey - cy * ex)),
        );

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

        let range_sq = p.range_max * p.range_max;
        for (k, seg) in self.segments.iter().enumerate() {
            // The pass above cancels digits (a × b is large far from the origin), so it only
            // rejects clear back faces; the exact test follows for the rest.
            if scratch.cross[k] < -ORIENTATION_SLACK && !self.two_sided[k] {
                continue;
            }
            let (mut ia, mut ib) = (seg[0] as usize, seg[1] as usize);
            let mut ra = Vec2::new(self.start_x[k] - cx, self.start_y[k] - cy);
            let mut rb = ra + Vec2::new(self.edge_x[k], self.edge_y[k]);
            let mut cross = ra.perp_dot(rb);
            if cross <= 0.0 && !(self.two_sided[k] && cross < 0.0) {
                continue;
            }
            if cross < 0.0 {
                std::mem::swap(&mut ia, &mut ib);
                std::mem::swap(&mut ra, &mut rb);
                cross = -cross;
            }
            let edge = rb - ra;
            let along = (-ra.dot(edge) / edge.length_squared()).clamp(0.0, 1.0);
            if (ra + along * edge).length_squared() > range_sq {
                continue;
            }
            // Rays from `first` to `end - 1` lie between the directions of a and b.
            let first = rays_before(&mut scratch.vertex_rays_before, ia, ra) as usize;
            let end = rays_before(&mut scratch.vertex_rays_before, ib, rb) as usize;
            let (dir_x, dir_y) = (&scratch.dir_x, &scratch.dir_y);
            if end >= first {
                fill_rays(out, dir_x, dir_y, first, end, cross, edge);
            } else {
                // The segment spans the direction straight behind the sensor.
                fill_rays(out, dir_x, dir_y, first, n, cross, edge);
                fill_rays(out, dir_x, dir_y, 0, end, cross, edge);
            }
        }
    }
}

/// Lowers the ranges of rays `lo..hi` to their hit distance `cross / (d × edge)` on one
/// segment.
#[inline(always)]
fn fill_rays(
    out: &mut [f32],
    dir_x: &[f32],
    dir_y: &[f32],
    lo: usize,
    hi: usize,
    cross: f32,
    edge: Vec2,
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
        let t = if den > 0.0 {
            cross / den
        } else {
            f32::INFINITY
        };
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
