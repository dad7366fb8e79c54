//! The ego-centric occupancy crop.

use lidar_encode::{MapView, OccupancyGrid, OccupancyParams, Pose, Sampling};

use crate::common::Rng;

const S: usize = 64;
/// Metres a crop pixel at the defaults (10 m / 64).
const P: f32 = 10.0 / 64.0;

/// A map of `n x n` pixels of 0.05 m whose drivable pixels satisfy `drivable(x, y)` at their
/// centres.
fn map_data(n: usize, origin: (f32, f32), drivable: impl Fn(f32, f32) -> bool) -> Vec<u8> {
    let res = 0.05;
    let mut data = vec![0u8; n * n];
    for row in 0..n {
        for col in 0..n {
            let x = origin.0 + (col as f32 + 0.5) * res;
            let y = origin.1 + (n as f32 - row as f32 - 0.5) * res;
            data[row * n + col] = if drivable(x, y) { 255 } else { 0 };
        }
    }
    data
}

fn crop(map: &MapView<'_>, pose: Pose, sampling: Sampling) -> Vec<f32> {
    let grid = OccupancyGrid::new(OccupancyParams {
        sampling,
        ..OccupancyParams::default()
    })
    .unwrap();
    let mut out = vec![0.0f32; S * S];
    grid.encode(map, pose, &mut out).unwrap();
    out
}

#[test]
fn map_rows_count_from_the_top() {
    let data = map_data(40, (-1.0, -1.0), |_, y| y > 0.5);
    let map = MapView::new(&data, 40, 40, 0.05, (-1.0, -1.0)).unwrap();
    assert_eq!(map.pixel_at(-1.0, 0.99), Some((0, 0)));
    assert_eq!(map.pixel_at(0.99, -1.0), Some((39, 39)));
    assert_eq!(map.pixel_at(1.0, 0.0), None);
    assert_eq!(data[0], 255);
    assert_eq!(data[39 * 40], 0);
}

#[test]
fn a_wall_ahead_appears_at_the_row_of_its_distance() {
    let origin = (-10.0, -10.0);
    for (yaw, d) in [(0.0f32, 2.0f32), (0.0, 3.3), (0.0, 4.6), (1.0, 2.7)] {
        // Drivable up to distance `d` ahead of a car at the origin heading `yaw`.
        let (c, s) = (yaw.cos(), yaw.sin());
        let data = map_data(400, origin, |x, y| x * c + y * s < d);
        let map = MapView::new(&data, 400, 400, 0.05, origin).unwrap();
        let out = crop(&map, Pose::new(0.0, 0.0, yaw), Sampling::Nearest);
        for row in 0..S {
            let forward = (32.0 - row as f32 - 0.5) * P;
            // Skip rows within one map pixel of the wall, where either value is right.
            if (forward - d).abs() < 0.05 {
                continue;
            }
            let expected = if forward < d { 1.0 } else { 0.0 };
            assert!(
                (0..S).all(|col| out[row * S + col] == expected),
                "yaw {yaw} wall {d} row {row}"
            );
        }
    }
}

#[test]
fn turning_the_car_by_90_degrees_rotates_the_crop() {
    // Random blobs, with map pixel edges away from the crop's sample points.
    let origin = (-10.013, -10.007);
    let mut rng = Rng::seed(5);
    let blobs: Vec<(f32, f32, f32)> = (0..25)
        .map(|_| {
            (
                rng.uniform(-6.0, 6.0),
                rng.uniform(-6.0, 6.0),
                rng.uniform(0.3, 1.5),
            )
        })
        .collect();
    let data = map_data(400, origin, |x, y| {
        blobs
            .iter()
            .any(|&(bx, by, r)| (x - bx).powi(2) + (y - by).powi(2) < r * r)
    });
    let map = MapView::new(&data, 400, 400, 0.05, origin).unwrap();
    for (sampling, tol) in [(Sampling::Nearest, 0.0), (Sampling::Bilinear, 1e-3)] {
        let pose = Pose::new(0.4, -0.2, 0.25);
        let a = crop(&map, pose, sampling);
        let b = crop(
            &map,
            Pose {
                yaw: pose.yaw + core::f32::consts::FRAC_PI_2,
                ..pose
            },
            sampling,
        );
        assert!(a.iter().any(|&v| v > 0.5) && a.iter().any(|&v| v < 0.5));
        // Turning left by 90° puts what was ahead (top) on the car's right (right edge):
        // the new crop is the old one rotated clockwise.
        let mut mismatches = 0;
        for r in 0..S {
            for c in 0..S {
                if (b[r * S + c] - a[(S - 1 - c) * S + r]).abs() > tol {
                    mismatches += 1;
                }
            }
        }
        assert_eq!(mismatches, 0, "{sampling:?}");
    }
}

#[test]
fn outside_the_map_is_not_drivable() {
    // A 1 m x 1 m all-drivable map around the origin.
    let data = vec![1u8; 20 * 20];
    let map = MapView::new(&data, 20, 20, 0.05, (-0.5, -0.5)).unwrap();
    let out = crop(&map, Pose::new(0.0, 0.0, 0.0), Sampling::Nearest);
    let inside = out.iter().filter(|&&v| v == 1.0).count();
    // About 1 m² of (10/64 m)² pixels, and nothing else.
    assert!((36..=49).contains(&inside), "{inside}");
    assert_eq!(out[0], 0.0);
    assert_eq!(out[32 * S + 32], 1.0);
    // A car far away from the map sees nothing drivable.
    let far = crop(&map, Pose::new(100.0, -40.0, 2.0), Sampling::Bilinear);
    assert!(far.iter().all(|&v| v == 0.0));
}

#[test]
fn area_sampling_gives_the_drivable_fraction() {
    // Drivable left of the line y = 0 ... which runs through the car, along its heading.
    let origin = (-10.0, -10.0);
    let data = map_data(400, origin, |_, y| y > 0.0);
    let map = MapView::new(&data, 400, 400, 0.05, origin).unwrap();
    // Shift the car by half a crop pixel so the boundary halves columns 31.
    let out = crop(&map, Pose::new(0.0, -0.5 * P, 0.0), Sampling::Area { n: 8 });
    for r in 0..S {
        assert_eq!(out[r * S + 30], 1.0);
        assert!((out[r * S + 31] - 0.5).abs() < 0.2, "{}", out[r * S + 31]);
        assert_eq!(out[r * S + 33], 0.0);
    }
    let mut bytes = vec![0u8; S * S];
    let grid = OccupancyGrid::new(OccupancyParams::default()).unwrap();
    grid.encode(&map, Pose::new(0.0, 0.0, 0.0), &mut bytes)
        .unwrap();
    assert_eq!(bytes[0], 255);
    assert_eq!(bytes[S * S - 1], 0);
}
