//! The shipped racecar_gym tracks: loading, frames, centreline queries, start poses.

use glam::Vec2;
use racing_track::{Track, TrackError};
use rand::SeedableRng;

const SHIPPED: [&str; 4] = ["austria", "columbia", "treitlstrasse", "treitlstrasse_v2"];

fn angle_diff(a: f32, b: f32) -> f32 {
    (a - b + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

#[test]
fn names_lists_the_shipped_tracks() {
    let names = Track::names();
    for name in SHIPPED {
        assert!(
            names.iter().any(|n| n == name),
            "{name} missing from {names:?}"
        );
    }
}

#[test]
fn unknown_track_lists_the_available_ones() {
    let err = Track::load("monza").unwrap_err();
    assert!(matches!(err, TrackError::UnknownTrack { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("monza") && msg.contains("austria"), "{msg}");
}

#[test]
fn every_track_loads_with_walls_centreline_and_starts() {
    for name in SHIPPED {
        let t0 = std::time::Instant::now();
        let track = Track::load(name).unwrap();
        println!(
            "{name}: loaded in {:?}, {} wall loops, {} segments",
            t0.elapsed(),
            track.walls.len(),
            track.n_wall_segments()
        );
        assert_eq!(track.name, name);
        assert!(
            track.walls.len() >= 2,
            "{name}: {} loops",
            track.walls.len()
        );
        assert_eq!(track.grid_starts.len(), 4);
        assert_eq!(track.grid_starts[0].position(), Vec2::new(1.3, 0.1));
        let c = &track.centreline;
        // s = 0 on the start line (x = 0) and the loop heads in +x there (Columbia is already
        // curving there, 14° left).
        assert!(
            c.points[0].x.abs() < 0.06,
            "{name}: first point {:?}",
            c.points[0]
        );
        assert!(
            angle_diff(c.heading_at(0.0), 0.0).abs() < 0.3,
            "{name}: heading {} at {:?}",
            c.heading_at(0.0),
            c.points[0]
        );
        assert_eq!(c.s[0], 0.0);
        assert!(c.s.windows(2).all(|w| w[1] > w[0]));
        assert!(
            c.points.last().unwrap().distance(c.points[0]) < 0.15,
            "{name}: loop not closed"
        );
        assert!(
            c.points.iter().all(|&p| track.drivable.is_drivable(p)),
            "{name}: centreline leaves the track"
        );
        // The mid-line is halfway between the walls (up to the smoothing on tight corners).
        let mean_off: f32 = c
            .width_left
            .iter()
            .zip(&c.width_right)
            .map(|(l, r)| (l - r).abs())
            .sum::<f32>()
            / c.len() as f32;
        assert!(mean_off < 0.05, "{name}: mean |left - right| {mean_off}");
        for pose in &track.grid_starts {
            assert!(
                track.drivable.is_drivable(pose.position()),
                "{name}: {pose:?} off the track"
            );
            assert!(
                track.wall_distance(pose.position()) > 0.15,
                "{name}: {pose:?}"
            );
        }
    }
}

#[test]
fn map_frame_matches_racecar_gym() {
    let track = Track::load("austria").unwrap();
    let m = &track.drivable;
    assert_eq!(
        (m.width, m.height, m.resolution, m.origin),
        (2000, 2000, 0.05, Vec2::new(-50.0, -50.0))
    );
    // racecar_gym: row = int(2000 - (y + 50) / 0.05), col = int((x + 50) / 0.05).
    for p in [
        Vec2::new(0.01, 0.01),
        Vec2::new(12.34, -5.67),
        Vec2::new(-49.99, 49.99),
    ] {
        let expect = (
            (2000.0 - (p.y + 50.0) / 0.05) as usize,
            ((p.x + 50.0) / 0.05) as usize,
        );
        assert_eq!(m.world_to_pixel(p), Some(expect), "{p}");
        let centre = m.pixel_to_world(expect.0, expect.1);
        assert!((centre - p).abs().max_element() <= 0.025 + 1e-4);
    }
    assert_eq!(m.world_to_pixel(Vec2::new(-50.01, 0.0)), None);
    assert!(!m.is_drivable(Vec2::new(60.0, 0.0)));
    assert!(m.is_drivable(Vec2::ZERO));
}

#[test]
fn projection_local_and_global_agree() {
    let track = Track::load("treitlstrasse").unwrap();
    let c = &track.centreline;
    let mut hint = None;
    // Walk the loop 0.3 m left of the centreline, a little more than one lap.
    let mut s = 0.0;
    while s < c.length * 1.1 {
        let p = c.point_at(s);
        let n = Vec2::from_angle(c.heading_at(s)).perp();
        let q = p + n * 0.3;
        let local = c.project(q, hint);
        let global = c.project(q, None);
        assert_eq!(local.index, global.index, "s {s}");
        assert!(
            angle_diff(local.s, c.wrap(s)).abs() < 0.05 || (local.s - c.wrap(s)).abs() < 0.05,
            "s {s}: {local:?}"
        );
        assert!((local.lateral - 0.3).abs() < 0.03, "s {s}: {local:?}");
        hint = Some(local.index);
        s += 0.37;
    }
    // A jump across the track falls back to the global search.
    let far = c.point_at(c.length * 0.5);
    assert_eq!(c.project(far, Some(0)).index, c.project(far, None).index);
}

#[test]
fn queries_wrap_around() {
    let track = Track::load("columbia").unwrap();
    let c = &track.centreline;
    for s in [0.0, 1.5, 33.3] {
        assert!((c.point_at(s) - c.point_at(s + c.length)).length() < 1e-3);
        assert!((c.point_at(s) - c.point_at(s - 2.0 * c.length)).length() < 1e-2);
        assert!((c.curvature_at(s) - c.curvature_at(s + c.length)).abs() < 1e-4);
        let (l, r) = c.widths_at(s);
        assert!(l > 0.5 && r > 0.5, "{l} {r}");
    }
    assert!((c.wrap(-0.1) - (c.length - 0.1)).abs() < 1e-3);
}

#[test]
fn random_starts_are_central_and_deterministic() {
    let track = Track::load("austria").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let poses: Vec<_> = (0..300).map(|_| track.random_start(&mut rng)).collect();
    let mut rng2 = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    assert_eq!(poses[0], track.random_start(&mut rng2));
    let mut s_values = Vec::new();
    for pose in &poses {
        let p = pose.position();
        assert!(track.drivable.is_drivable(p));
        let proj = track.centreline.project(p, None);
        let (l, r) = track.centreline.widths_at(proj.s);
        assert!(track.wall_distance(p) > 0.25 * (l + r), "{pose:?}");
        assert!(angle_diff(pose.yaw, proj.heading).abs() < 1e-4);
        s_values.push(proj.s / track.centreline.length);
    }
    // Spread over the whole lap: every tenth of it gets some starts.
    for decile in 0..10 {
        let n = s_values
            .iter()
            .filter(|&&f| (f * 10.0) as usize == decile)
            .count();
        assert!(n > 5, "decile {decile}: {n} starts");
    }
}
