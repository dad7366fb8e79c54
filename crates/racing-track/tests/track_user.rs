//! User tracks: a synthetic centreline CSV and a synthetic ROS map, and every error path.

use std::f32::consts::{FRAC_PI_2, TAU};
use std::path::{Path, PathBuf};

use glam::Vec2;
use racing_track::{Pose, Track, TrackError};

mod common;
use common::{gray_png, scratch, scratch_file};

/// An ellipse centreline with semi-axes 6 m x 4 m, counter-clockwise, in the CSV format.
fn oval_csv(n: usize) -> String {
    let mut s = String::from("# x_m,y_m,w_tr_right_m,w_tr_left_m\n");
    for k in 0..n {
        let a = k as f32 / n as f32 * TAU;
        s += &format!("{:.4},{:.4},0.8,0.9\n", 6.0 * a.cos(), 4.0 * a.sin());
    }
    s
}

#[test]
fn csv_oval_builds_a_track() {
    let path = scratch_file("oval", "oval.csv", oval_csv(200));
    let track = Track::from_centreline_csv(&path, 0.05).unwrap();
    assert_eq!(track.name, "oval");
    let c = &track.centreline;
    // Ramanujan's perimeter of a 6 x 4 ellipse: 31.73 m.
    assert!((c.length - 31.73).abs() < 0.1, "{}", c.length);
    assert!(c.points[0].distance(Vec2::new(6.0, 0.0)) < 1e-3);
    assert!(
        (track.start.yaw - FRAC_PI_2).abs() < 0.05,
        "{:?}",
        track.start
    );
    assert_eq!(track.grid_starts, vec![track.start]);
    for k in 0..c.len() {
        assert!(
            (c.width_left[k] - 0.9).abs() < 0.05 && (c.width_right[k] - 0.8).abs() < 0.05,
            "{k}"
        );
        assert!(c.curvature[k] > 0.0, "counter-clockwise oval turns left");
    }
    assert_eq!(track.walls.len(), 2);
    let stats = track.stats();
    // Tightest curvature of the ellipse: a / b² at the ends of the long axis: radius 16/6 m.
    assert!((stats.min_radius_m - 16.0 / 6.0).abs() < 0.1, "{stats:?}");
    assert!((stats.min_width_m - 1.7).abs() < 0.06, "{stats:?}");
    // At (6, 0) the loop heads +y: the left (0.9 m) is inwards, the right (0.8 m) outwards.
    let m = &track.drivable;
    assert!(m.is_drivable(Vec2::new(6.75, 0.0)) && !m.is_drivable(Vec2::new(6.85, 0.0)));
    assert!(m.is_drivable(Vec2::new(5.15, 0.0)) && !m.is_drivable(Vec2::new(5.05, 0.0)));
}

/// A ring of free space (radii 3 m to 4.5 m) on a 12 m x 12 m map centred on the origin:
/// free = 254, occupied = 0, unknown = 205 outside, as ROS map_saver writes them.
fn ring_pixels(res: f32) -> (usize, Vec<u8>) {
    let n = (12.0 / res) as usize;
    let mut px = vec![0u8; n * n];
    for row in 0..n {
        for col in 0..n {
            let p = Vec2::new(
                -6.0 + (col as f32 + 0.5) * res,
                6.0 - (row as f32 + 0.5) * res,
            );
            let r = p.length();
            px[row * n + col] = if (3.0..4.5).contains(&r) {
                254
            } else if r < 4.8 {
                0
            } else {
                205
            };
        }
    }
    (n, px)
}

fn write_pgm(path: &Path, n: usize, px: &[u8]) {
    let mut bytes = format!("P5\n# CREATOR: test\n{n} {n}\n255\n").into_bytes();
    bytes.extend_from_slice(px);
    std::fs::write(path, bytes).unwrap();
}

fn write_png(path: &Path, n: usize, px: &[u8]) {
    std::fs::write(path, gray_png(n, n, px)).unwrap();
}

const RING_YAML: &str = "image: ring.IMG\nresolution: 0.05\norigin: [-6.0, -6.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

fn ring_dir(tag: &str, ext: &str) -> PathBuf {
    let dir = scratch(tag);
    let (n, px) = ring_pixels(0.05);
    match ext {
        "pgm" => write_pgm(&dir.join("ring.pgm"), n, &px),
        _ => write_png(&dir.join("ring.png"), n, &px),
    }
    std::fs::write(dir.join("ring.yaml"), RING_YAML.replace("IMG", ext)).unwrap();
    dir
}

#[test]
fn ros_ring_map_builds_a_track_both_ways_round() {
    for (ext, yaw, sign) in [("pgm", FRAC_PI_2, 1.0f32), ("png", -FRAC_PI_2, -1.0)] {
        let dir = ring_dir(&format!("ring-{ext}"), ext);
        let track = Track::from_ros_map(dir.join("ring.yaml"), Pose::new(3.75, 0.0, yaw)).unwrap();
        let c = &track.centreline;
        let s = track.stats();
        assert!((c.length - TAU * 3.75).abs() < 0.3, "{ext}: {s:?}");
        assert!(
            (s.min_width_m - 1.5).abs() < 0.1 && (s.mean_width_m - 1.5).abs() < 0.06,
            "{ext}: {s:?}"
        );
        assert!(
            c.points[0].distance(Vec2::new(3.75, 0.0)) < 0.06,
            "{ext}: {:?}",
            c.points[0]
        );
        // Driving direction follows the start yaw: counter-clockwise turns left, clockwise right.
        let mean_k = c.curvature.iter().sum::<f32>() / c.len() as f32;
        assert!(
            (mean_k - sign / 3.75).abs() < 0.01,
            "{ext}: mean curvature {mean_k}"
        );
        assert!(c.project(Vec2::new(0.0, 3.75 * sign), None).s > 0.2 * c.length);
        assert!(c.project(Vec2::new(0.0, 3.75 * sign), None).s < 0.3 * c.length);
        assert_eq!(track.walls.len(), 2);
    }
}

fn ros_err(dir: &Path, start: Pose) -> TrackError {
    Track::from_ros_map(dir.join("ring.yaml"), start).unwrap_err()
}

#[test]
fn ros_ring_map_with_a_diagonal_start_line() {
    let dir = ring_dir("ring-diag", "png");
    let a = 0.25 * std::f32::consts::PI;
    let start = Pose::new(3.75 * a.cos(), 3.75 * a.sin(), a + FRAC_PI_2);
    let track = Track::from_ros_map(dir.join("ring.yaml"), start).unwrap();
    let c = &track.centreline;
    assert!((c.length - TAU * 3.75).abs() < 0.3, "{}", c.length);
    assert!(
        c.points[0].distance(start.position()) < 0.06,
        "{:?}",
        c.points[0]
    );
    assert!(c.curvature.iter().all(|&k| k > 0.0));
}

#[test]
fn ros_map_errors_name_the_file_and_problem() {
    let start = Pose::new(3.75, 0.0, FRAC_PI_2);
    let dir = ring_dir("ros-errors", "pgm");
    let yaml = dir.join("ring.yaml");

    let err = Track::from_ros_map(dir.join("nope.yaml"), start).unwrap_err();
    assert!(
        matches!(err, TrackError::NotFound { .. }) && err.to_string().contains("nope.yaml"),
        "{err}"
    );

    std::fs::write(&yaml, RING_YAML.replace("resolution: 0.05\n", "")).unwrap();
    let err = ros_err(&dir, start);
    assert!(
        matches!(err, TrackError::Yaml { .. }) && err.to_string().contains("resolution"),
        "{err}"
    );

    std::fs::write(&yaml, RING_YAML.replace("0.05", "fast")).unwrap();
    let err = ros_err(&dir, start);
    assert!(
        err.to_string().contains("resolution") && err.to_string().contains("ring.yaml"),
        "{err}"
    );

    std::fs::write(&yaml, "image: [unclosed\n").unwrap();
    assert!(matches!(ros_err(&dir, start), TrackError::Yaml { .. }));

    std::fs::write(
        &yaml,
        RING_YAML.replace("[-6.0, -6.0, 0.0]", "[-6.0, -6.0, 0.5]"),
    )
    .unwrap();
    assert!(ros_err(&dir, start).to_string().contains("origin"));

    std::fs::write(
        &yaml,
        RING_YAML.replace("IMG", "missing.pgm").replace("ring.", ""),
    )
    .unwrap();
    let err = ros_err(&dir, start);
    assert!(
        matches!(err, TrackError::NotFound { .. }) && err.to_string().contains("missing.pgm"),
        "{err}"
    );

    std::fs::write(&yaml, RING_YAML.replace("IMG", "pgm")).unwrap();
    std::fs::write(dir.join("bad.pgm"), b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    std::fs::write(&yaml, RING_YAML.replace("ring.IMG", "bad.pgm")).unwrap();
    let err = ros_err(&dir, start);
    assert!(
        matches!(err, TrackError::Image { .. }) && err.to_string().contains("bad.pgm"),
        "{err}"
    );

    std::fs::write(dir.join("short.pgm"), b"P5\n100 100\n255\n\x00\x00").unwrap();
    std::fs::write(&yaml, RING_YAML.replace("ring.IMG", "short.pgm")).unwrap();
    let err = ros_err(&dir, start);
    assert!(
        matches!(err, TrackError::Image { .. }) && err.to_string().contains("truncated"),
        "{err}"
    );

    std::fs::write(dir.join("text.pgm"), b"hello").unwrap();
    std::fs::write(&yaml, RING_YAML.replace("ring.IMG", "text.pgm")).unwrap();
    assert!(matches!(ros_err(&dir, start), TrackError::Image { .. }));

    std::fs::write(&yaml, RING_YAML.replace("IMG", "pgm")).unwrap();
    let err = ros_err(&dir, Pose::new(0.0, 0.0, 0.0));
    assert!(
        matches!(err, TrackError::StartNotDrivable { .. }) && err.to_string().contains("ring.pgm"),
        "{err}"
    );

    // A straight corridor: free space that does not come back to the start line.
    let n = 100;
    let mut px = vec![0u8; n * n];
    for row in 40..60 {
        for col in 5..95 {
            px[row * n + col] = 254;
        }
    }
    write_pgm(&dir.join("corridor.pgm"), n, &px);
    std::fs::write(
        &yaml,
        RING_YAML
            .replace("ring.IMG", "corridor.pgm")
            .replace("-6.0, -6.0", "-2.5, -2.5"),
    )
    .unwrap();
    let err = ros_err(&dir, Pose::new(0.0, 0.0, 0.0));
    assert!(matches!(err, TrackError::NotClosed { .. }), "{err}");
}

fn csv_err(tag: &str, text: &str) -> TrackError {
    let dir = scratch(tag);
    let path = dir.join(format!("{tag}.csv"));
    std::fs::write(&path, text).unwrap();
    let err = Track::from_centreline_csv(&path, 0.05).unwrap_err();
    assert!(err.to_string().contains(&format!("{tag}.csv")), "{err}");
    err
}

#[test]
fn csv_errors_name_the_file_and_problem() {
    let err = Track::from_centreline_csv("/nonexistent/track.csv", 0.05).unwrap_err();
    assert!(matches!(err, TrackError::NotFound { .. }), "{err}");

    let mut text = oval_csv(50);
    text += "1.0,2.0,abc,0.5\n";
    let err = csv_err("badnum", &text);
    assert!(
        matches!(err, TrackError::Csv { line: 52, .. }) && err.to_string().contains("abc"),
        "{err}"
    );

    let err = csv_err("fields", "# header\n1,2,3\n");
    assert!(matches!(err, TrackError::Csv { line: 2, .. }), "{err}");

    let err = csv_err("few", "0,0,1,1\n1,0,1,1\n");
    assert!(
        matches!(err, TrackError::TooFewPoints { found: 2, .. }),
        "{err}"
    );

    // Half an oval: the last point is far from the first.
    let half: String = oval_csv(100)
        .lines()
        .take(51)
        .map(|l| format!("{l}\n"))
        .collect();
    let err = csv_err("open", &half);
    assert!(
        matches!(err, TrackError::NotClosed { .. }) && err.to_string().contains("not closed"),
        "{err}"
    );

    let err = csv_err("width", &oval_csv(50).replacen("0.8,0.9", "0.8,-0.9", 3));
    assert!(
        matches!(err, TrackError::Csv { line: 2, .. }) && err.to_string().contains("widths"),
        "{err}"
    );

    let dir = scratch("res");
    std::fs::write(dir.join("res.csv"), oval_csv(50)).unwrap();
    let err = Track::from_centreline_csv(dir.join("res.csv"), 0.0).unwrap_err();
    assert!(
        matches!(err, TrackError::Invalid { .. }) && err.to_string().contains("resolution"),
        "{err}"
    );
}

#[test]
fn track_dir_errors() {
    let src = racing_track::tracks_dir().join("treitlstrasse");
    let dir = scratch("dir").join("treitlstrasse");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["treitlstrasse.yml", "drivable_area.png", "starts.csv"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    assert!(Track::from_dir(&dir).is_ok());

    // A progress map of another size than the drivable area.
    let (n, px) = ring_pixels(0.05);
    write_png(&dir.join("progress_u16.png"), n, &px);
    let err = Track::from_dir(&dir).unwrap_err();
    assert!(
        matches!(
            err,
            TrackError::ImageSize {
                width: 2000,
                found_width: 240,
                ..
            }
        ),
        "{err}"
    );
    std::fs::remove_file(dir.join("progress_u16.png")).unwrap();

    // racecar_gym's original second start, 5 cm inside the wall of this map.
    std::fs::write(dir.join("starts.csv"), "1.3,0.1,0\n1.0,-0.7,0\n").unwrap();
    let err = Track::from_dir(&dir).unwrap_err();
    assert!(
        matches!(err, TrackError::StartNotDrivable { .. })
            && err.to_string().contains("starts.csv"),
        "{err}"
    );

    std::fs::write(dir.join("starts.csv"), "# x,y,yaw\n1.3,0.1,0\n1.0,zero,0\n").unwrap();
    let err = Track::from_dir(&dir).unwrap_err();
    assert!(
        matches!(err, TrackError::Csv { line: 3, .. }) && err.to_string().contains("starts.csv"),
        "{err}"
    );
    std::fs::remove_file(dir.join("starts.csv")).unwrap();
    assert!(matches!(
        Track::from_dir(&dir).unwrap_err(),
        TrackError::NotFound { .. }
    ));

    std::fs::write(
        dir.join("treitlstrasse.yml"),
        "name: x\nmap:\n  origin: [-50, -50, 0]\n",
    )
    .unwrap();
    let err = Track::from_dir(&dir).unwrap_err();
    assert!(
        matches!(err, TrackError::Yaml { .. }) && err.to_string().contains("resolution"),
        "{err}"
    );
}

// ---- One resolver for every `--track` value ----

use racing_track::{parse_pose, resolve_track, TrackSource};

fn spec(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

#[test]
fn resolver_takes_names_folders_ros_maps_and_csvs() {
    assert_eq!(
        TrackSource::identify("austria", None).unwrap(),
        TrackSource::Shipped("austria".into())
    );
    let shipped = racing_track::tracks_dir().join("columbia");
    assert_eq!(
        TrackSource::identify(&spec(&shipped), None).unwrap(),
        TrackSource::Folder(shipped.clone())
    );
    // A racecar_gym track YAML stands for its folder.
    assert_eq!(
        TrackSource::identify(&spec(&shipped.join("columbia.yml")), None).unwrap(),
        TrackSource::Folder(shipped)
    );

    let dir = ring_dir("resolve-ros", "png");
    let start = parse_pose("3.75, 0, 1.5707964").unwrap();
    let track = resolve_track(&spec(&dir.join("ring.yaml")), Some(start)).unwrap();
    assert!((track.centreline.length - TAU * 3.75).abs() < 0.3);
    assert_eq!(track.start, start);

    let csv = dir.join("oval.csv");
    std::fs::write(&csv, oval_csv(200)).unwrap();
    let track = resolve_track(&spec(&csv), None).unwrap();
    assert_eq!(track.name, "oval");
}

#[test]
fn ros_map_start_comes_from_the_yaml_key_or_an_error_asks_for_it() {
    let dir = ring_dir("resolve-start", "pgm");
    let yaml = dir.join("ring.yaml");
    let err = resolve_track(&spec(&yaml), None).unwrap_err();
    assert!(
        matches!(err, TrackError::NoStartPose { .. })
            && err.to_string().contains("ring.yaml")
            && err.to_string().contains("--start X,Y,YAW"),
        "{err}"
    );
    let text = std::fs::read_to_string(&yaml).unwrap();
    std::fs::write(
        &yaml,
        format!("{text}start_pose: [3.75, 0.0, -1.5707964]\n"),
    )
    .unwrap();
    let track = resolve_track(&spec(&yaml), None).unwrap();
    assert_eq!(track.start, Pose::new(3.75, 0.0, -FRAC_PI_2));
    // --start wins over the key.
    let given = Pose::new(3.75, 0.0, FRAC_PI_2);
    assert_eq!(
        resolve_track(&spec(&yaml), Some(given)).unwrap().start,
        given
    );

    std::fs::write(&yaml, format!("{text}start_pose: [3.75, oops]\n")).unwrap();
    let err = resolve_track(&spec(&yaml), None).unwrap_err();
    assert!(err.to_string().contains("start_pose"), "{err}");
}

#[test]
fn resolver_errors_name_the_file_or_the_names() {
    let err = resolve_track("austira", None).unwrap_err();
    assert!(
        matches!(err, TrackError::UnknownTrack { .. }) && err.to_string().contains("austria"),
        "{err}"
    );
    let err = resolve_track("maps/nowhere.yaml", None).unwrap_err();
    assert!(
        matches!(err, TrackError::NotFound { .. }) && err.to_string().contains("nowhere.yaml"),
        "{err}"
    );
    let dir = scratch("resolve-errors");
    let odd = dir.join("track.txt");
    std::fs::write(&odd, "hello").unwrap();
    let err = resolve_track(&spec(&odd), None).unwrap_err();
    assert!(
        matches!(err, TrackError::UnknownSource { .. }) && err.to_string().contains("track.txt"),
        "{err}"
    );
    let other = dir.join("other.yaml");
    std::fs::write(&other, "name: x\n").unwrap();
    let err = resolve_track(&spec(&other), None).unwrap_err();
    assert!(err.to_string().contains("other.yaml"), "{err}");
    let broken = dir.join("broken.yaml");
    std::fs::write(&broken, "image: [unclosed\n").unwrap();
    let err = resolve_track(&spec(&broken), None).unwrap_err();
    assert!(err.to_string().contains("broken.yaml"), "{err}");
    // --start beside a source with its own start line is refused, not ignored.
    let err = resolve_track("austria", Some(Pose::default())).unwrap_err();
    assert!(
        matches!(err, TrackError::StartNotApplicable { .. }),
        "{err}"
    );
}

#[test]
fn start_poses_parse_or_say_why_not() {
    assert_eq!(parse_pose("1,-2.5,0.5").unwrap(), Pose::new(1.0, -2.5, 0.5));
    for bad in ["", "1,2", "1,2,3,4", "1,x,3", "1,2,NaN", "1,inf,0"] {
        let err = parse_pose(bad).unwrap_err();
        assert!(matches!(err, TrackError::BadPose { .. }), "{bad}: {err}");
    }
}
