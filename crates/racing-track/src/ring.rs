//! An in-memory ring track: the annulus between two circles about the origin, driven
//! counter-clockwise.
//!
//! Its geometry is known in closed form (centreline radius `(r_in + r_out) / 2`, curvature the
//! inverse of that everywhere, widths `(r_out − r_in) / 2` on each side), which makes it the track
//! of tests that check a controller or the simulator against exact values, with no file to write.

use std::f32::consts::{FRAC_PI_2, PI, TAU};

use glam::Vec2;

use super::{Centreline, GridMap, Pose, Track, TrackError, WallIndex, SPACING_M};

/// Largest distance (m) between a wall polygon's chord and its circle: each wall is a regular
/// polygon with its vertices on the circle, fine enough that scans and wall distances agree with
/// the circle's to a millimetre.
pub const RING_WALL_TOLERANCE_M: f32 = 0.001;

/// Free margin around the outer wall in the raster (m).
const MARGIN_M: f32 = 1.0;

/// Most raster pixels a side (the shipped maps have 2000).
const MAX_SIDE_PX: usize = 20_000;

impl Track {
    /// The ring between the circles of `inner_radius` and `outer_radius` (m) about the origin,
    /// driven counter-clockwise; the drivable raster has `resolution` metres per pixel.
    ///
    /// The start/finish line and the only grid start are at `(r, 0)` heading `+y`, with
    /// `r = (inner_radius + outer_radius) / 2` the centreline radius. The walls are regular
    /// polygons with their vertices on the two circles (within [`RING_WALL_TOLERANCE_M`]), the
    /// outer one counter-clockwise and the inner one clockwise; the centreline is the circle of
    /// radius `r` sampled every [`SPACING_M`] or less, from the start.
    ///
    /// # Errors
    /// [`TrackError::BadRing`] when a radius or the resolution is not finite and positive, when
    /// the inner radius is not below the outer one, or when the raster would exceed 20,000 pixels
    /// a side.
    pub fn ring(
        inner_radius: f32,
        outer_radius: f32,
        resolution: f32,
    ) -> Result<Track, TrackError> {
        let bad = |message: String| Err(TrackError::BadRing { message });
        for (name, v) in [
            ("inner radius", inner_radius),
            ("outer radius", outer_radius),
            ("resolution", resolution),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if inner_radius >= outer_radius {
            return bad(format!(
                "inner radius {inner_radius} m must be below the outer radius {outer_radius} m"
            ));
        }
        let side_m = 2.0 * (outer_radius + MARGIN_M);
        let side = (side_m / resolution).ceil();
        if side > MAX_SIDE_PX as f32 {
            return bad(format!(
                "a {side_m} m raster at {resolution} m/px is {side} pixels a side, more than \
                 {MAX_SIDE_PX}"
            ));
        }
        let side = side as usize;

        let outer = circle(outer_radius, polygon_sides(outer_radius));
        let mut inner = circle(inner_radius, polygon_sides(inner_radius));
        // Drivable on the left: the outer wall counter-clockwise (as built), the inner clockwise.
        inner.reverse();
        let walls = vec![outer, inner];
        let wall_index = WallIndex::new(&walls);

        let origin = Vec2::splat(-0.5 * side as f32 * resolution);
        let mut drivable = GridMap::new(side, side, resolution, origin);
        for row in 0..side {
            for col in 0..side {
                let r = drivable.pixel_to_world(row, col).length();
                if r > inner_radius && r < outer_radius {
                    drivable.data[row * side + col] = 1;
                }
            }
        }

        let radius = 0.5 * (inner_radius + outer_radius);
        let samples = ((TAU * radius / SPACING_M).ceil() as usize).max(3);
        let centreline = Centreline::new(circle(radius, samples), &wall_index);
        let start = Pose::new(radius, 0.0, FRAC_PI_2);
        Ok(Track {
            name: "ring".into(),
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

/// Sides of a regular polygon inscribed in a circle of `radius` whose chords stay within
/// [`RING_WALL_TOLERANCE_M`] of it: the sagitta `r (1 − cos(π / n))` is at most the tolerance.
fn polygon_sides(radius: f32) -> usize {
    let half_angle = (1.0 - (RING_WALL_TOLERANCE_M / radius).min(1.0)).acos();
    ((PI / half_angle.max(1e-6)).ceil() as usize).clamp(16, 1 << 20)
}

/// `n` points evenly spaced counter-clockwise on the circle of `radius` about the origin, the
/// first at `(radius, 0)`.
fn circle(radius: f32, n: usize) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let a = (k as f64 / n as f64 * std::f64::consts::TAU) as f32;
            Vec2::new(radius * a.cos(), radius * a.sin())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_is_the_annulus() {
        let track = Track::ring(4.0, 6.0, 0.05).unwrap();
        let c = &track.centreline;
        // The centreline is the circle of radius 5, from the start at (5, 0), counter-clockwise.
        assert!((c.length - TAU * 5.0).abs() < 0.01, "{}", c.length);
        assert!(c.points[0].distance(Vec2::new(5.0, 0.0)) < 1e-6);
        assert!(c.points.iter().all(|p| (p.length() - 5.0).abs() < 1e-4));
        assert!(c.s.windows(2).all(|w| w[1] - w[0] <= SPACING_M + 1e-5));
        for s in [0.0, 7.0, 20.0, 30.0] {
            let (l, r) = c.widths_at(s);
            assert!(
                (l - 1.0).abs() < 2e-3 && (r - 1.0).abs() < 2e-3,
                "{s}: {l} {r}"
            );
            assert!((c.curvature_at(s) - 0.2).abs() < 2e-3, "{s}");
        }
        assert_eq!(track.start, Pose::new(5.0, 0.0, FRAC_PI_2));
        assert_eq!(track.grid_starts, vec![track.start]);
        // Walls: outer counter-clockwise, inner clockwise, both within a millimetre of the circle.
        assert!(crate::boundary::signed_area(&track.walls[0]) > 0.0);
        assert!(crate::boundary::signed_area(&track.walls[1]) < 0.0);
        for (wall, r) in track.walls.iter().zip([6.0, 4.0]) {
            for k in 0..wall.len() {
                let mid = 0.5 * (wall[k] + wall[(k + 1) % wall.len()]);
                assert!(r - mid.length() <= RING_WALL_TOLERANCE_M + 1e-5);
            }
        }
        assert!((track.wall_distance(Vec2::new(0.0, -5.5)) - 0.5).abs() < 2e-3);
    }

    #[test]
    fn raster_is_drivable_exactly_between_the_circles() {
        let track = Track::ring(2.0, 3.0, 0.1).unwrap();
        let map = &track.drivable;
        for (p, drivable) in [
            (Vec2::new(2.5, 0.0), true),
            (Vec2::new(0.0, -2.95), true),
            (Vec2::new(-2.05, 0.0), true),
            (Vec2::ZERO, false),
            (Vec2::new(1.9, 0.0), false),
            (Vec2::new(0.0, 3.1), false),
        ] {
            assert_eq!(map.is_drivable(p), drivable, "{p}");
        }
        // The ring's area, π (3² − 2²), to within the pixels along the two circles.
        let area = map.drivable_count() as f32 * 0.01;
        assert!((area - PI * 5.0).abs() < 0.5, "{area}");
    }

    #[test]
    fn bad_dimensions_are_errors_naming_the_value() {
        for (inner, outer, res, word) in [
            (0.0, 2.0, 0.05, "inner radius"),
            (f32::NAN, 2.0, 0.05, "inner radius"),
            (1.0, f32::INFINITY, 0.05, "outer radius"),
            (1.0, 2.0, -0.05, "resolution"),
            (3.0, 2.0, 0.05, "below the outer radius"),
            (2.0, 2.0, 0.05, "below the outer radius"),
            (1.0, 2.0, 1e-5, "pixels a side"),
        ] {
            let err = Track::ring(inner, outer, res).unwrap_err();
            assert!(
                matches!(err, TrackError::BadRing { .. }) && err.to_string().contains(word),
                "{inner} {outer} {res}: {err}"
            );
        }
    }
}
