//! Wall extraction: marching squares on the drivable raster, then Douglas–Peucker simplification.
//!
//! The contour runs through the midpoints between the centres of drivable and non-drivable
//! pixels, i.e. along the pixel edges with 45° chamfers at the corners of the staircase. The
//! simplification keeps every vertex of the result within a tolerance of that contour.

use std::collections::HashMap;

use glam::Vec2;

use super::GridMap;

/// Default simplification tolerance (m): the walls stay within 1 cm of the marching-squares contour.
pub const WALL_TOLERANCE_M: f32 = 0.01;

/// Non-drivable islands with a smaller area than this (m²) are treated as map noise and dropped.
///
/// 0.01 m² is four pixels of a 5 cm map: specks that small are scanner noise in a ROS map, not
/// obstacles a 1:10 car could hit.
pub const MIN_ISLAND_AREA_M2: f32 = 0.01;

/// Edges of a marching-squares cell, as pairs traced by each of the 16 corner cases.
#[derive(Clone, Copy)]
enum Edge {
    T,
    R,
    B,
    L,
}

/// Segments of each case; corner bits are TL = 8, TR = 4, BR = 2, BL = 1 (1 = drivable).
/// The two saddles (5, 10) keep diagonal drivable corners apart, so walls never let the car slip
/// between two pixels that only touch at a corner.
const CASES: [&[(Edge, Edge)]; 16] = {
    use Edge::*;
    [
        &[],
        &[(L, B)],
        &[(B, R)],
        &[(L, R)],
        &[(T, R)],
        &[(T, R), (L, B)],
        &[(T, B)],
        &[(T, L)],
        &[(T, L)],
        &[(T, B)],
        &[(T, L), (B, R)],
        &[(T, R)],
        &[(L, R)],
        &[(B, R)],
        &[(L, B)],
        &[],
    ]
};

/// Traces the boundary of the drivable pixels as closed loops in world coordinates.
///
/// Each loop is oriented with the drivable area on its left (the outer wall counter-clockwise,
/// islands clockwise); the first point is not repeated. Pixels outside the map count as not
/// drivable, so every loop closes.
pub fn marching_squares(map: &GridMap) -> Vec<Vec<Vec2>> {
    let (w, h) = (map.width as i64, map.height as i64);
    // Vertices are keyed by doubled pixel-centre coordinates (2 * col, 2 * row), offset by 2 so
    // that the padding row/column at -1 stays non-negative.
    let key = |x: i64, y: i64| -> u64 { (((y + 2) as u64) << 32) | (x + 2) as u64 };
    let mut links: HashMap<u64, [u64; 2]> = HashMap::new();
    let mut link = |a: u64, b: u64| {
        for (from, to) in [(a, b), (b, a)] {
            let slot = links.entry(from).or_insert([u64::MAX; 2]);
            if slot[0] == u64::MAX {
                slot[0] = to;
            } else {
                slot[1] = to;
            }
        }
    };
    for i in -1..h {
        // Skip rows of cells whose two pixel rows are both empty; most of a track map is.
        let row_any = |r: i64| {
            r >= 0
                && r < h
                && map.data[(r * w) as usize..((r + 1) * w) as usize]
                    .iter()
                    .any(|&v| v != 0)
        };
        if !row_any(i) && !row_any(i + 1) {
            continue;
        }
        for j in -1..w {
            let g = |r: i64, c: i64| map.get(r as isize, c as isize) as usize;
            let case = g(i, j) << 3 | g(i, j + 1) << 2 | g(i + 1, j + 1) << 1 | g(i + 1, j);
            for &(a, b) in CASES[case] {
                let pos = |e: Edge| match e {
                    Edge::T => key(2 * j + 1, 2 * i),
                    Edge::B => key(2 * j + 1, 2 * i + 2),
                    Edge::L => key(2 * j, 2 * i + 1),
                    Edge::R => key(2 * j + 2, 2 * i + 1),
                };
                link(pos(a), pos(b));
            }
        }
    }
    let to_world = |k: u64| {
        let x = (k & 0xffff_ffff) as f32 - 2.0;
        let y = (k >> 32) as f32 - 2.0;
        map.pixel_to_world(0, 0) + Vec2::new(x * 0.5, -y * 0.5) * map.resolution
    };
    // Walk the loops in key order so that the result does not depend on hash order.
    let mut starts: Vec<u64> = links.keys().copied().collect();
    starts.sort_unstable();
    let mut visited: HashMap<u64, ()> = HashMap::with_capacity(links.len());
    let mut loops = Vec::new();
    for start in starts {
        if visited.contains_key(&start) {
            continue;
        }
        let mut pts = Vec::new();
        let (mut prev, mut cur) = (u64::MAX, start);
        loop {
            visited.insert(cur, ());
            pts.push(to_world(cur));
            let [a, b] = links[&cur];
            let next = if a != prev { a } else { b };
            prev = cur;
            cur = next;
            if cur == start {
                break;
            }
        }
        loops.push(pts);
    }
    orient(&mut loops);
    loops
}

/// Signed area of a closed polygon (m²), positive when counter-clockwise.
pub fn signed_area(pts: &[Vec2]) -> f32 {
    let n = pts.len();
    let mut a = 0.0f64;
    for k in 0..n {
        let (p, q) = (pts[k], pts[(k + 1) % n]);
        a += (p.x as f64) * (q.y as f64) - (q.x as f64) * (p.y as f64);
    }
    (a * 0.5) as f32
}

/// Orients the largest loop counter-clockwise and all others clockwise (drivable on the left for
/// one connected drivable region with holes).
pub(crate) fn orient(loops: &mut [Vec<Vec2>]) {
    let areas: Vec<f32> = loops.iter().map(|l| signed_area(l)).collect();
    let outer = (0..loops.len()).max_by(|&a, &b| areas[a].abs().total_cmp(&areas[b].abs()));
    for (k, l) in loops.iter_mut().enumerate() {
        let want_ccw = Some(k) == outer;
        if (areas[k] > 0.0) != want_ccw {
            l.reverse();
        }
    }
}

/// Drops loops enclosing less than `min_area` (m²), except the outer one.
pub fn drop_small_loops(loops: &mut Vec<Vec<Vec2>>, min_area: f32) {
    let max = loops
        .iter()
        .map(|l| signed_area(l).abs())
        .fold(0.0, f32::max);
    loops.retain(|l| {
        let a = signed_area(l).abs();
        a >= min_area || a == max
    });
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t).distance(p)
}

/// Douglas–Peucker simplification of a closed loop: every dropped point lies within `tol` of the
/// simplified loop. Loops that would collapse below 3 points are returned unchanged.
pub fn simplify_closed(pts: &[Vec2], tol: f32) -> Vec<Vec2> {
    let n = pts.len();
    if n < 4 {
        return pts.to_vec();
    }
    // A closed loop has no natural end points: split it at point 0 and the point farthest from it,
    // both of which belong to any good approximation.
    let far = (1..n)
        .max_by(|&a, &b| {
            pts[a]
                .distance_squared(pts[0])
                .total_cmp(&pts[b].distance_squared(pts[0]))
        })
        .unwrap();
    let mut keep = vec![false; n + 1];
    keep[0] = true;
    keep[far] = true;
    keep[n] = true;
    let at = |k: usize| pts[k % n];
    let mut stack = vec![(0usize, far), (far, n)];
    while let Some((a, b)) = stack.pop() {
        let mut worst = (0.0f32, 0usize);
        for k in a + 1..b {
            let d = point_segment_distance(at(k), at(a), at(b));
            if d > worst.0 {
                worst = (d, k);
            }
        }
        if worst.0 > tol {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    let out: Vec<Vec2> = (0..n).filter(|&k| keep[k]).map(|k| pts[k]).collect();
    if out.len() < 3 {
        pts.to_vec()
    } else {
        out
    }
}

/// Walls of a raster: marching squares, small islands dropped, simplified within `tol` (m).
pub fn extract_walls(map: &GridMap, tol: f32) -> Vec<Vec<Vec2>> {
    let mut loops = marching_squares(map);
    drop_small_loops(&mut loops, MIN_ISLAND_AREA_M2);
    loops.iter().map(|l| simplify_closed(l, tol)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_block_gives_one_ccw_loop() {
        let mut map = GridMap::new(6, 6, 1.0, Vec2::ZERO);
        for r in 1..5 {
            for c in 1..5 {
                map.data[r * 6 + c] = 1;
            }
        }
        let loops = marching_squares(&map);
        assert_eq!(loops.len(), 1);
        // The contour of a 4x4 block through edge midpoints: a 4x4 square with cut corners.
        let a = signed_area(&loops[0]);
        assert!((a - (16.0 - 4.0 * 0.125)).abs() < 1e-4, "area {a}");
        let s = simplify_closed(&loops[0], 0.01);
        assert_eq!(s.len(), 8, "{s:?}");
    }

    /// Distance from `p` to a closed polyline.
    fn loop_distance(p: Vec2, lp: &[Vec2]) -> f32 {
        (0..lp.len())
            .map(|k| point_segment_distance(p, lp[k], lp[(k + 1) % lp.len()]))
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn simplified_disk_stays_within_tolerance() {
        // A disk of radius 3 m on a 5 cm raster: every slope of the staircase occurs.
        let n = 160;
        let mut map = GridMap::new(n, n, 0.05, Vec2::splat(-4.0));
        for r in 0..n {
            for c in 0..n {
                map.data[r * n + c] = (map.pixel_to_world(r, c).length() < 3.0) as u8;
            }
        }
        let contour = marching_squares(&map);
        assert_eq!(contour.len(), 1);
        let simple = simplify_closed(&contour[0], WALL_TOLERANCE_M);
        assert!(simple.len() < contour[0].len());
        for p in &contour[0] {
            assert!(loop_distance(*p, &simple) <= WALL_TOLERANCE_M + 1e-5);
        }
        // The contour itself lies within half a pixel diagonal of the true circle.
        for p in &simple {
            assert!((p.length() - 3.0).abs() < 0.036, "{p}");
        }
    }

    #[test]
    fn hole_is_clockwise() {
        let mut map = GridMap::new(7, 7, 1.0, Vec2::ZERO);
        for r in 1..6 {
            for c in 1..6 {
                map.data[r * 7 + c] = (r != 3 || c != 3) as u8;
            }
        }
        let loops = marching_squares(&map);
        assert_eq!(loops.len(), 2);
        let areas: Vec<f32> = loops.iter().map(|l| signed_area(l)).collect();
        assert!(
            areas.iter().any(|&a| a > 0.0) && areas.iter().any(|&a| a < 0.0),
            "{areas:?}"
        );
    }
}
