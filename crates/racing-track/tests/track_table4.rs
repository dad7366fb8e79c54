//! The shipped tracks against the paper's Table 4 (length, min width, min radius).
//!
//! - Length: Table 4 lists racecar_gym's progress normaliser (the largest chessboard wavefront
//!   distance from the start line), which `progress_length_m` reproduces; checked to ±3 %.
//!   The mid-line `length_m` is longer (Euclidean, and it does not cut the corners); it is
//!   checked against the values this crate measures, to ±2 %, to catch regressions.
//! - Min width: our wall-to-wall width perpendicular to the mid-line comes within 0.1 m of
//!   Table 4 on all three tracks; checked to ±0.15 m.
//! - Min radius: Table 4's radii (2.78 / 7.68 / 3.55 m) are 2.6–5.2 times larger than the tightest
//!   mid-line curve on the maps even with a 6 m curvature window, so they must measure something
//!   else (a corner's overall radius, perhaps); we only check that ours is below Table 4 and
//!   within ±15 % of what this crate measures with its 1 m window.

use racing_track::{Track, TrackStats};

struct Row {
    name: &'static str,
    table_length: f32,
    table_min_width: f32,
    table_min_radius: f32,
    our_length: f32,
    our_min_radius: f32,
}

const ROWS: [Row; 3] = [
    Row {
        name: "austria",
        table_length: 79.45,
        table_min_width: 1.86,
        table_min_radius: 2.78,
        our_length: 94.2,
        our_min_radius: 0.77,
    },
    Row {
        name: "columbia",
        table_length: 61.20,
        table_min_width: 3.53,
        table_min_radius: 7.68,
        our_length: 77.7,
        our_min_radius: 2.96,
    },
    Row {
        name: "treitlstrasse",
        table_length: 51.65,
        table_min_width: 0.89,
        table_min_radius: 3.55,
        our_length: 60.2,
        our_min_radius: 0.68,
    },
];

fn close(value: f32, target: f32, rel: f32) -> bool {
    (value - target).abs() <= rel * target
}

#[test]
fn stats_match_table_4() {
    for row in &ROWS {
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
        assert!(
            (s.min_width_m - row.table_min_width).abs() <= 0.15,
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
