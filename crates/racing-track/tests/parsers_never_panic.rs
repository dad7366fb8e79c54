//! Bad track files never panic: every parser of a user's track files (the racecar_gym layout's
//! YAML, `drivable_area.png`, `starts.csv` and the wall mesh `walls.obj`; a ROS `map_server`
//! YAML with its PGM or PNG; a centreline CSV) gets random bytes and structured mutations of a valid small track
//! (`fuzz_inputs`, fixed seed), and must answer each with a track or an error that names a
//! file of the track. The files are only read: each is checked unchanged afterwards.

use std::f32::consts::{FRAC_PI_2, TAU};
use std::path::{Path, PathBuf};

use fuzz_inputs::proptest::prelude::*;
use fuzz_inputs::proptest::sample::select;
use fuzz_inputs::{binary_file, check, text_file, Field};
use racing_track::{Pose, Track, TrackError};

mod common;
use common::{fix_png_crcs, gray_png, scratch};

const SIDE: usize = 100;
const RES: f32 = 0.1;

/// A ring of drivable pixels (radii 2.5 m to 4.5 m) on a 10 m square map centred on the origin:
/// `free` inside the ring, `wall` elsewhere.
fn ring(free: u8, wall: u8) -> Vec<u8> {
    let mut px = vec![wall; SIDE * SIDE];
    for row in 0..SIDE {
        for col in 0..SIDE {
            let x = -5.0 + (col as f32 + 0.5) * RES;
            let y = 5.0 - (row as f32 + 0.5) * RES;
            if (2.5..4.5).contains(&x.hypot(y)) {
                px[row * SIDE + col] = free;
            }
        }
    }
    px
}

fn png(px: &[u8]) -> Vec<u8> {
    gray_png(SIDE, SIDE, px)
}

fn pgm(px: &[u8]) -> Vec<u8> {
    let mut out = format!("P5\n# map_saver\n{SIDE} {SIDE}\n255\n").into_bytes();
    out.extend_from_slice(px);
    out
}

/// The IHDR width and height of a PNG (big-endian, after the 8-byte signature and the chunk's
/// length and type).
const PNG_SIZE_FIELDS: [Field; 2] = [
    Field {
        offset: 16,
        bytes: 4,
        big_endian: true,
    },
    Field {
        offset: 20,
        bytes: 4,
        big_endian: true,
    },
];

/// PNG inputs: mutations with the checksums left broken, and with them repaired.
fn png_inputs(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        binary_file(valid.clone(), PNG_SIZE_FIELDS.to_vec()),
        binary_file(valid, PNG_SIZE_FIELDS.to_vec()).prop_map(fix_png_crcs),
    ]
}

const TRACK_YAML: &str = "name: ring\nmap:\n  resolution: 0.1\n  origin: [-5.0, -5.0, 0.0]\n  \
                          checkpoints: 5\nstart_line: [3.5, 0.0, 1.5707964]\n";
const STARTS: &str = "# x_m,y_m,yaw_rad\n3.5,0.0,1.5707964\n3.4,-0.6,1.5707964\n";
const ROS_YAML_PGM: &str = "image: ring.pgm\nresolution: 0.1\norigin: [-5.0, -5.0, 0.0]\n\
                            negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
const ROS_YAML_PNG: &str = "image: ring.png\nresolution: 0.1\norigin: [-5.0, -5.0, 0.0]\n";

fn start() -> Pose {
    Pose::new(3.5, 0.0, FRAC_PI_2)
}

fn centreline_csv() -> String {
    let mut s = String::from("# x_m,y_m,w_tr_right_m,w_tr_left_m\n");
    for k in 0..48 {
        let a = k as f32 / 48.0 * TAU;
        s += &format!("{:.4},{:.4},0.9,1.0\n", 3.5 * a.cos(), 3.5 * a.sin());
    }
    s
}

/// racecar_gym-style wall mesh of the ring: 1 m tall prisms of 48 sides just inside its two
/// edges (radii 4.45 m and 2.55 m), as `v` lines and quad faces in the `v/vt/vn` form.
fn walls_obj() -> String {
    let mut s = String::from("# Blender\nmtllib Walls.mtl\no Walls\nvt 0 0\nvn 1 0 0\n");
    let n = 48;
    for (wall, radius) in [4.45f32, 2.55].iter().enumerate() {
        for z in [0.0, 1.0] {
            for k in 0..n {
                let a = k as f32 / n as f32 * TAU;
                s += &format!("v {:.6} {:.6} {z:.6}\n", radius * a.cos(), radius * a.sin());
            }
        }
        let base = 1 + wall * 2 * n;
        for k in 0..n {
            let (a, b) = (base + k, base + (k + 1) % n);
            s += &format!("f {a}/1/1 {b}/1/1 {}/1/1 {}/1/1\n", b + n, a + n);
        }
    }
    s
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    files.sort();
    files
}

/// The property of every case: a track, or an error that names a file in `dir`; and every file
/// as it was.
fn judge(dir: &Path, result: Result<Track, TrackError>) -> Result<bool, String> {
    let before = snapshot(dir);
    let verdict = match result {
        Ok(_) => Ok(true),
        Err(e) if e.to_string().contains(&*dir.to_string_lossy()) => Ok(false),
        Err(e) => Err(format!("the error does not name a file of the track: {e}")),
    };
    if snapshot(dir) != before {
        return Err("a file of the track changed".into());
    }
    verdict
}

/// A racecar_gym-layout track directory with `file` replaced by `bytes`.
fn track_dir(dir: &Path, file: &str, bytes: &[u8]) {
    std::fs::write(dir.join("ring.yml"), TRACK_YAML).unwrap();
    std::fs::write(dir.join("drivable_area.png"), png(&ring(255, 0))).unwrap();
    std::fs::write(dir.join("starts.csv"), STARTS).unwrap();
    std::fs::write(dir.join(file), bytes).unwrap();
}

#[test]
fn the_valid_inputs_load() {
    let dir = scratch("valid").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    track_dir(&dir, "starts.csv", STARTS.as_bytes());
    let t = Track::from_dir(&dir).unwrap();
    assert_eq!(t.grid_starts.len(), 2);
    std::fs::write(dir.join("ring.pgm"), pgm(&ring(254, 0))).unwrap();
    std::fs::write(dir.join("ring.png"), png(&ring(254, 0))).unwrap();
    for yaml in [ROS_YAML_PGM, ROS_YAML_PNG] {
        std::fs::write(dir.join("map.yaml"), yaml).unwrap();
        Track::from_ros_map(dir.join("map.yaml"), start()).unwrap();
    }
    std::fs::write(dir.join("line.csv"), centreline_csv()).unwrap();
    Track::from_centreline_csv(dir.join("line.csv"), 0.1).unwrap();
    let dir = scratch("valid-mesh").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    track_dir(&dir, "walls.obj", walls_obj().as_bytes());
    let t = Track::from_dir(&dir).unwrap();
    assert!(t.has_mesh_walls() && t.walls.len() == 2);
}

#[test]
fn racecar_gym_yaml_never_panics() {
    let dir = scratch("gym-yaml").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    check("racecar_gym track YAML", text_file(TRACK_YAML), |bytes| {
        track_dir(&dir, "ring.yml", bytes);
        judge(&dir, Track::from_dir(&dir))
    });
}

#[test]
fn drivable_area_png_never_panics() {
    let dir = scratch("gym-png").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    check(
        "drivable_area.png",
        png_inputs(png(&ring(255, 0))),
        |bytes| {
            track_dir(&dir, "drivable_area.png", bytes);
            judge(&dir, Track::from_dir(&dir))
        },
    );
}

#[test]
fn starts_csv_never_panics() {
    let dir = scratch("gym-starts").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    check("starts.csv", text_file(STARTS), |bytes| {
        track_dir(&dir, "starts.csv", bytes);
        judge(&dir, Track::from_dir(&dir))
    });
}

#[test]
fn walls_obj_never_panics() {
    let dir = scratch("gym-obj").join("ring");
    std::fs::create_dir_all(&dir).unwrap();
    check("walls.obj", text_file(&walls_obj()), |bytes| {
        track_dir(&dir, "walls.obj", bytes);
        judge(&dir, Track::from_dir(&dir))
    });
}

#[test]
fn ros_map_yaml_never_panics() {
    let dir = scratch("ros-yaml");
    std::fs::write(dir.join("ring.pgm"), pgm(&ring(254, 0))).unwrap();
    check("ROS map_server YAML", text_file(ROS_YAML_PGM), |bytes| {
        std::fs::write(dir.join("map.yaml"), bytes).unwrap();
        judge(&dir, Track::from_ros_map(dir.join("map.yaml"), start()))
    });
}

#[test]
fn ros_map_pgm_never_panics() {
    let dir = scratch("ros-pgm");
    std::fs::write(dir.join("map.yaml"), ROS_YAML_PGM).unwrap();
    // The header's digits are text: mutate them as numbers too.
    let valid = pgm(&ring(254, 0));
    let header = valid.len() - SIDE * SIDE;
    let inputs = prop_oneof![
        binary_file(valid.clone(), vec![]),
        text_file(std::str::from_utf8(&valid[..header]).unwrap()).prop_map(move |mut h| {
            h.extend_from_slice(&valid[header..]);
            h
        }),
    ];
    check("ROS map PGM", inputs, |bytes| {
        std::fs::write(dir.join("ring.pgm"), bytes).unwrap();
        judge(&dir, Track::from_ros_map(dir.join("map.yaml"), start()))
    });
}

#[test]
fn ros_map_png_never_panics() {
    let dir = scratch("ros-png");
    std::fs::write(dir.join("map.yaml"), ROS_YAML_PNG).unwrap();
    check("ROS map PNG", png_inputs(png(&ring(254, 0))), |bytes| {
        std::fs::write(dir.join("ring.png"), bytes).unwrap();
        judge(&dir, Track::from_ros_map(dir.join("map.yaml"), start()))
    });
}

#[test]
fn centreline_csv_never_panics() {
    let dir = scratch("csv");
    let resolutions = select(vec![
        0.1f32,
        0.05,
        0.5,
        0.0,
        -0.1,
        1e-7,
        f32::NAN,
        f32::INFINITY,
    ]);
    let inputs = (text_file(&centreline_csv()), resolutions);
    check("centreline CSV", inputs, |(bytes, res)| {
        std::fs::write(dir.join("line.csv"), bytes).unwrap();
        judge(&dir, Track::from_centreline_csv(dir.join("line.csv"), *res))
    });
}
