//! Centreline extraction from a drivable raster and a start pose.
//!
//! 1. A wavefront (Dijkstra with 8-neighbour steps of 1 and √2 pixels) runs from the start line
//!    in the driving direction; a band of pixels just behind the start line is blocked so that the
//!    wave can only go forward and arrives back at the start from behind after one lap.
//! 2. Exact distance transforms to the wall on the left and the wall on the right of the start
//!    are equal on the mid-line; in each iso-distance band of the wavefront, the centroid of the
//!    pixels where they (nearly) agree is one mid-line point, and the bands come in driving order.
//! 3. The points are smoothed lightly and resampled at [`SPACING_M`], starting at the start line.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec2;

use super::centreline::{resample_closed, smooth_closed, SPACING_M};
use super::edt::distance_transform;
use super::{GridMap, Pose};

/// Width of the iso-distance bands (m).
const BAND_M: f32 = 0.2;

/// Lateral reach (m) when looking for the walls on either side of the start line.
const MAX_HALF_WIDTH_M: f32 = 20.0;

/// Geodesic distances are kept as integers in 1/1000 px, so that the heap orders them exactly.
pub const STEP: u32 = 1000;
/// Cost of a diagonal step approximating Euclidean distance (√2 px).
const DIAG: u32 = 1414;

/// Extent of the start line: how far the drivable area reaches to the left and right of the start
/// along the normal of its heading (m).
fn start_line_extent(map: &GridMap, start: Pose) -> (f32, f32) {
    let p0 = Vec2::new(start.x, start.y);
    let normal = Vec2::from_angle(start.yaw).perp();
    let step = 0.25 * map.resolution;
    let reach = |sign: f32| {
        let mut d = 0.0;
        while d < MAX_HALF_WIDTH_M && map.is_drivable(p0 + normal * sign * (d + step)) {
            d += step;
        }
        d
    };
    (reach(1.0), reach(-1.0))
}

/// Geodesic distance from the start line (m), `f32::INFINITY` where the wave never arrives, and
/// whether the wave came back around to the pixels just behind the start line.
pub fn distance_from_start(map: &GridMap, start: Pose) -> (Vec<f32>, bool) {
    wavefront(map, start, DIAG)
}

/// Like [`distance_from_start`], with `diag` (in 1/1000 px) as the cost of a diagonal step:
/// 1414 approximates Euclidean distance, 1000 is racecar_gym's chessboard distance.
pub fn wavefront(map: &GridMap, start: Pose, diag: u32) -> (Vec<f32>, bool) {
    let (w, h) = (map.width, map.height);
    let res = map.resolution;
    let p0 = Vec2::new(start.x, start.y);
    let dir = Vec2::from_angle(start.yaw);
    let normal = dir.perp();
    let (left, right) = start_line_extent(map, start);
    let mut dist = vec![u32::MAX; w * h];
    let mut blocked = vec![false; w * h];
    let mut heap = BinaryHeap::new();
    let mut behind = Vec::new();
    // Only pixels near the start line matter for seeding and blocking.
    let reach = left.max(right) + 4.0 * res;
    let lo = map.world_to_pixel_clamped(p0 + Vec2::new(-reach, reach));
    let hi = map.world_to_pixel_clamped(p0 + Vec2::new(reach, -reach));
    for row in lo.0..=hi.0 {
        for col in lo.1..=hi.1 {
            let i = row * w + col;
            if map.data[i] == 0 {
                continue;
            }
            let q = map.pixel_to_world(row, col) - p0;
            let (along, lat) = (q.dot(dir), q.dot(normal));
            if lat > left + 2.0 * res || lat < -right - 2.0 * res {
                continue;
            }
            if (0.0..res).contains(&along) {
                dist[i] = 0;
                heap.push(Reverse((0u32, i)));
            } else if (-3.0 * res..0.0).contains(&along) {
                // Three pixels thick, so that no diagonal step can cross the barrier.
                blocked[i] = true;
            } else if (-5.0 * res..-3.0 * res).contains(&along) {
                behind.push(i);
            }
        }
    }
    while let Some(Reverse((d, i))) = heap.pop() {
        if d > dist[i] {
            continue;
        }
        let (r, c) = ((i / w) as isize, (i % w) as isize);
        for (dr, dc, cost) in [
            (-1, 0, STEP),
            (1, 0, STEP),
            (0, -1, STEP),
            (0, 1, STEP),
            (-1, -1, diag),
            (-1, 1, diag),
            (1, -1, diag),
            (1, 1, diag),
        ] {
            let (nr, nc) = (r + dr, c + dc);
            if !map.get(nr, nc) {
                continue;
            }
            // A diagonal step must not squeeze between two wall pixels that touch at a corner.
            if dr != 0 && dc != 0 && !(map.get(r + dr, c) && map.get(r, c + dc)) {
                continue;
            }
            let j = nr as usize * w + nc as usize;
            if blocked[j] {
                continue;
            }
            let nd = d + cost;
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(Reverse((nd, j)));
            }
        }
    }
    let max = dist
        .iter()
        .filter(|&&d| d != u32::MAX)
        .max()
        .copied()
        .unwrap_or(0);
    // Closed circuit: the pixels just behind the start line are reached, and late in the lap.
    let closed = !behind.is_empty()
        && behind
            .iter()
            .any(|&i| dist[i] != u32::MAX && dist[i] > max / 2);
    let scale = res / STEP as f32;
    let out = dist
        .iter()
        .map(|&d| {
            if d == u32::MAX {
                f32::INFINITY
            } else {
                d as f32 * scale
            }
        })
        .collect();
    (out, closed)
}

/// The mid-line between the walls on either side of the start line, as one point per
/// iso-distance band of `dist`, in driving order.
///
/// The non-drivable pixels are split into connected components; the two hit first to the left
/// and to the right of the start are the left and right walls. Their exact distance transforms
/// are equal on the mid-line, so each band's point is the centroid of its pixels where the two
/// distances differ by at most one pixel. Other components (obstacles) are ignored here.
pub fn midline_points(map: &GridMap, start: Pose, dist: &[f32]) -> Result<Vec<Vec2>, String> {
    // Work on the bounding box of the drivable pixels, padded by one non-drivable pixel all round
    // so that the outside is one component even where the track touches the map border.
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for (i, &v) in map.data.iter().enumerate() {
        if v != 0 {
            let (r, c) = (i / map.width, i % map.width);
            (r0, r1, c0, c1) = (r0.min(r), r1.max(r), c0.min(c), c1.max(c));
        }
    }
    if r0 == usize::MAX {
        return Err("no drivable pixels".into());
    }
    let (w, h) = (c1 - c0 + 3, r1 - r0 + 3);
    // Local pixel (lr, lc) is map pixel (lr + r0 - 1, lc + c0 - 1).
    let to_map = |li: usize| -> Option<usize> {
        let (lr, lc) = (li / w, li % w);
        (lr >= 1 && lc >= 1 && lr < h - 1 && lc < w - 1)
            .then(|| (lr + r0 - 1) * map.width + lc + c0 - 1)
    };
    let drivable: Vec<bool> = (0..w * h)
        .map(|li| to_map(li).is_some_and(|i| map.data[i] != 0))
        .collect();
    let labels = label_walls(w, h, &drivable);
    let p0 = start.position();
    let normal = Vec2::from_angle(start.yaw).perp();
    let wall_label = |sign: f32| -> Option<u32> {
        let step = 0.25 * map.resolution;
        let mut d = 0.0;
        while d < MAX_HALF_WIDTH_M {
            d += step;
            let (r, c) = map.world_to_pixel(p0 + normal * sign * d)?;
            if map.data[r * map.width + c] == 0 {
                return Some(labels[(r + 1 - r0) * w + c + 1 - c0]);
            }
        }
        None
    };
    let (Some(left), Some(right)) = (wall_label(1.0), wall_label(-1.0)) else {
        return Err(format!(
            "no wall within {MAX_HALF_WIDTH_M} m of the start on one side"
        ));
    };
    if left == right {
        return Err(
            "the walls left and right of the start line are connected: the track does not \
                    go around an inner wall"
                .into(),
        );
    }
    let d_left = distance_transform(w, h, |li| labels[li] == left);
    let d_right = distance_transform(w, h, |li| labels[li] == right);
    let max = dist
        .iter()
        .filter(|d| d.is_finite())
        .fold(0.0f32, |a, &b| a.max(b));
    let n_bands = (max / BAND_M) as usize + 1;
    let mut sum = vec![(0.0f64, 0.0f64, 0u32); n_bands];
    for li in 0..w * h {
        let Some(i) = to_map(li) else { continue };
        let d = dist[i];
        if d.is_finite() && (d_left[li] - d_right[li]).abs() <= 1.0 {
            let p = map.pixel_to_world(i / map.width, i % map.width);
            let b = &mut sum[((d / BAND_M) as usize).min(n_bands - 1)];
            b.0 += p.x as f64;
            b.1 += p.y as f64;
            b.2 += 1;
        }
    }
    Ok(sum
        .iter()
        .filter(|b| b.2 > 0)
        .map(|b| Vec2::new((b.0 / b.2 as f64) as f32, (b.1 / b.2 as f64) as f32))
        .collect())
}

/// Labels the 4-connected components of the non-drivable pixels (drivable pixels get `u32::MAX`).
fn label_walls(w: usize, h: usize, drivable: &[bool]) -> Vec<u32> {
    let mut labels = vec![u32::MAX; w * h];
    let mut next = 0;
    let mut stack = Vec::new();
    for seed in 0..w * h {
        if drivable[seed] || labels[seed] != u32::MAX {
            continue;
        }
        labels[seed] = next;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            let (r, c) = (i / w, i % w);
            let mut visit = |j: usize| {
                if !drivable[j] && labels[j] == u32::MAX {
                    labels[j] = next;
                    stack.push(j);
                }
            };
            if r > 0 {
                visit(i - w);
            }
            if r + 1 < h {
                visit(i + w);
            }
            if c > 0 {
                visit(i - 1);
            }
            if c + 1 < w {
                visit(i + 1);
            }
        }
        next += 1;
    }
    labels
}

/// Smooths and evenly resamples the mid-line points; sample 0 is the loop point nearest `start`.
pub fn finish_loop(raw: &[Vec2], start: Vec2) -> Vec<Vec2> {
    // ±0.3 m box filter, twice (≈ a Gaussian of σ 0.25 m): removes the pixel quantisation of the
    // band centroids while moving a 2.5 m-radius corner inwards by about 1 cm.
    let pts = smooth_closed(&resample_closed(raw, SPACING_M, start), 3, 2);
    resample_closed(&pts, SPACING_M, start)
}
