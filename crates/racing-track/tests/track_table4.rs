//! The shipped tracks against the paper's Table 4 (length, min width, min radius).
//!
//! - Length: Table 4 lists racecar_gym's progress normaliser (the largest chessboard wavefront
//!   distance from the start line), which `progress_length_m` reproduces; checked to ±3 %.
//!   The mid-line `length_m` is longer (Euclidean, and it does not cut the corners); it is
//!   checked against the values this crate measures, to ±2 %, to catch regressions.
//! - Min width: the wall-to-wall width perpendicular to the mid-line against the raster walls
//!   (the map the paper measured) comes within 0.1 m of Table 4 on all three tracks; checked to
//!   ±0.15 m. Against the mesh walls the car drives between (the default walls) Austria is
//!   0.23 m narrower than Table 4, its walls standing 7–10 cm inside the raster edge; that width
//!   is checked against what this crate measures, to ±0.03 m.
//! - Min radius: Table 4's radii (2.78 / 7.68 / 3.55 m) are 2.6–5.2 times larger than the tightest
//!   mid-line curve on the maps even with a 6 m curvature window, so they must measure something
//!   else (a corner's overall radius, perhaps); we only check that ours is below Table 4 and
//!   within ±15 % of what this crate measures with its 1 m window.

use racing_track::PAPER_TABLE4;
use racing_track::{Centreline, PaperTrackRow, Track, TrackStats, WallIndex, WallSource};

/// What this crate measures (mid-line length, 1 m-window min radius, min width between the mesh
/// walls), per Table 4 row, to catch regressions.
const OURS: [(&str, f32, f32, f32); 3] = [
    ("austria", 94.2, 0.77, 1.63),
    ("columbia", 77.7, 2.96, 3.45),
    ("treitlstrasse", 60.2, 0.68, 0.96),
];

struct Row {
    name: &'static str,
    table_length: f32,
    table_min_width: f32,
    table_min_radius: f32,
    our_length: f32,
    our_min_radius: f32,
    our_min_width: f32,
}

fn rows() -> Vec<Row> {
    PAPER_TABLE4
        .iter()
        .map(|p: &PaperTrackRow| {
            let (_, our_length, our_min_radius, our_min_width) = *OURS
                .iter()
                .find(|(name, ..)| *name == p.track)
                .expect("a measured row per Table 4 row");
            Row {
                name: p.track,
                table_length: p.length_m,
                table_min_width: p.min_width_m,
                table_min_radius: p.min_radius_m,
                our_length,
                our_min_radius,
                our_min_width,
            }
        })
        .collect()
}

fn close(value: f32, target: f32, rel: f32) -> bool {
    (value - target).abs() <= rel * target
}

#[test]
fn stats_match_table_4() {
    for row in &rows() {
        let track = Track::load(row.name).unwrap();
        let s: TrackStats = track.stats();
        println!(
            "{}: {s:?}, {} wall segments",
            row.name,
            track.n_wall_segments()
        );
        assert!(
            close(s.progress_length_m, row.table_length, 0.03),
            "{}: progress length {s:?}",
            row.name
        );
        assert!(
            close(s.length_m, row.our_length, 0.02),
            "{}: length {s:?}",
            row.name
        );
        let raster = WallIndex::new(track.walls_for(WallSource::Raster));
        let raster_line = Centreline::new(track.centreline.points.clone(), &raster);
        let raster_min_width = (0..raster_line.len())
            .map(|k| raster_line.width_left[k] + raster_line.width_right[k])
            .fold(f32::INFINITY, f32::min);
        assert!(
            (raster_min_width - row.table_min_width).abs() <= 0.15,
            "{}: min width between the raster walls {raster_min_width}",
            row.name
        );
        assert!(
            (s.min_width_m - row.our_min_width).abs() <= 0.03,
            "{}: min width {s:?}",
            row.name
        );
        assert!(
            s.min_radius_m < row.table_min_radius,
            "{}: min radius {s:?}",
            row.name
        );
        assert!(
            close(s.min_radius_m, row.our_min_radius, 0.15),
            "{}: min radius {s:?}",
            row.name
        );
        assert!(s.mean_width_m >= s.min_width_m);
    }
}

#[test]
fn stats_serialise_to_json() {
    let s = Track::load("columbia").unwrap().stats();
    let json = serde_json::to_value(s).unwrap();
    for key in [
        "length_m",
        "progress_length_m",
        "min_width_m",
        "min_radius_m",
        "mean_width_m",
    ] {
        assert!(
            json[key].as_f64().is_some_and(|v| v > 0.0),
            "{key} in {json}"
        );
    }
}
