//! The LiDAR: the fast caster against parry's ray casts and against closed forms.

use racing_sim::glam::Vec2;
use racing_sim::lidar::{CastScratch, LidarParams, ParryCaster, ScanLayout, SegmentCaster};
use racing_sim::track::GridMap;
use racing_sim::Track;
use rand::SeedableRng;

/// The largest difference between two scans (m).
fn worst_gap(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Rays on which two scans agree within 1 mm.
fn count_within_1mm(a: &[f32], b: &[f32]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| (*x - *y).abs() < 1e-3)
        .count()
}

fn polygon(radius: f32, n: usize, centre: Vec2) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            centre + radius * Vec2::new(a.cos(), a.sin())
        })
        .collect()
}

#[test]
fn segment_caster_agrees_with_parry_on_the_shipped_tracks() {
    for name in ["austria", "columbia", "treitlstrasse"] {
        let track = Track::load(name).unwrap();
        let p = LidarParams::default();
        let fast = SegmentCaster::new(p.clone(), &track.walls, Some(&track.drivable));
        let two_sided = SegmentCaster::new(p.clone(), &track.walls, None);
        let parry = ParryCaster::new(p.clone(), &track.walls);
        let (mut a, mut b, mut c) = (vec![0.0; 1080], vec![0.0; 1080], vec![0.0; 1080]);
        let mut scratch = CastScratch::default();
        let (mut agree, mut total) = (0usize, 0usize);
        let cl = &track.centreline;
        for k in 0..40 {
            let s = k as f32 / 40.0 * cl.length;
            let yaw = cl.heading_at(s) + 0.4 * (k as f32 * 1.7).sin();
            let pos = cl.point_at(s);
            fast.scan(pos, yaw, &mut a, &mut scratch);
            two_sided.scan(pos, yaw, &mut c, &mut scratch);
            parry.scan(pos, yaw, &mut b);
            // Back-face culling changes no range (beyond the vertex-assignment tolerance).
            let worst = worst_gap(&a, &c);
            assert!(worst < 1e-3, "{name} at s = {s}: {worst}");
            total += a.len();
            agree += count_within_1mm(&a, &b);
        }
        // parry occasionally misses a ray that passes exactly through a polyline vertex.
        assert!(
            agree as f64 / total as f64 > 0.999,
            "{name}: {agree}/{total}"
        );
    }
}

#[test]
fn segment_caster_agrees_with_parry_on_mesh_and_raster_walls() {
    use racing_sim::track::WallSource;
    for name in ["austria", "columbia", "treitlstrasse", "treitlstrasse_v2"] {
        let track = Track::load(name).unwrap();
        let cl = &track.centreline;
        // Along the centreline, and 60 % of the way to either wall (inside both kinds of walls:
        // the mesh stands at most ~0.12 m off the raster's edge).
        let poses: Vec<(Vec2, f32)> = (0..60)
            .map(|k| {
                let s = k as f32 / 60.0 * cl.length;
                let (l, r) = cl.widths_at(s);
                let normal = Vec2::from_angle(cl.heading_at(s)).perp();
                let lateral = [0.0, 0.6 * l, -0.6 * r][k % 3];
                let yaw = cl.heading_at(s) + 0.9 * (k as f32 * 1.7).sin();
                (cl.point_at(s) + lateral * normal, yaw)
            })
            .collect();
        for source in [WallSource::Mesh, WallSource::Raster] {
            let walls = track.walls_for(source);
            for p in [LidarParams::default(), LidarParams::racecar_gym()] {
                let label = format!("{name}, {source:?} walls, {:?}", p.layout);
                // What the environment builds: mesh loops culled by their own orientation, raster
                // loops by probing the raster.
                let fast = SegmentCaster::for_track(p.clone(), &track, source);
                if source == WallSource::Mesh {
                    assert_eq!(fast.n_two_sided(), 0, "{label}");
                }
                let two_sided = SegmentCaster::new(p.clone(), walls, None);
                let parry = ParryCaster::new(p.clone(), walls);
                let n = p.n_rays;
                let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let mut scratch = CastScratch::default();
                let mut agree = 0usize;
                for &(pos, yaw) in &poses {
                    fast.scan(pos, yaw, &mut a, &mut scratch);
                    two_sided.scan(pos, yaw, &mut c, &mut scratch);
                    parry.scan(pos, yaw, &mut b);
                    let worst = worst_gap(&a, &c);
                    assert!(worst < 1e-3, "{label} at {pos}: culling changed {worst}");
                    agree += count_within_1mm(&a, &b);
                }
                let share = agree as f64 / (poses.len() * n) as f64;
                assert!(share > 0.999, "{label}: {share} agree with parry");
            }
        }
    }
}

#[test]
fn ranges_inside_a_circular_room_match_the_closed_form() {
    let radius = 5.0;
    let room = vec![polygon(radius, 2000, Vec2::ZERO)];
    let caster = SegmentCaster::new(LidarParams::default(), &room, None);
    let mut out = vec![0.0; 1080];
    let mut scratch = CastScratch::default();
    let origin = Vec2::new(1.0, -0.5);
    let yaw = 0.3;
    caster.scan(origin, yaw, &mut out, &mut scratch);
    let p = caster.params();
    for (i, &r) in out.iter().enumerate() {
        let (s, c) = (yaw + p.ray_angle(i)).sin_cos();
        let d = Vec2::new(c, s);
        // |o + t d| = R  =>  t = -o.d + sqrt((o.d)^2 - |o|^2 + R^2)
        let od = origin.dot(d);
        let t = -od + (od * od - origin.length_squared() + radius * radius).sqrt();
        // The polygon lies inside the circle by at most R (1 - cos(pi/n)) = 6e-6 m.
        assert!((r - t).abs() < 2e-3, "ray {i}: {r} vs {t}");
    }
}

#[test]
fn rays_run_counter_clockwise_from_the_right() {
    // One wall, 2 m to the car's right (the car looks along +x, so the wall is at y = -2).
    let wall = vec![vec![
        Vec2::new(-10.0, -2.0),
        Vec2::new(10.0, -2.0),
        Vec2::new(10.0, -2.1),
        Vec2::new(-10.0, -2.1),
    ]];
    let caster = SegmentCaster::new(LidarParams::default(), &wall, None);
    let mut out = vec![0.0; 1080];
    caster.scan(Vec2::ZERO, 0.0, &mut out, &mut CastScratch::default());
    let right = 360; // about -45°: towards the wall
    let left = 1080 - 1 - 360;
    let angle = caster.params().ray_angle(right);
    assert!(
        (out[right] - 2.0 / (-angle).sin()).abs() < 1e-3,
        "{}",
        out[right]
    );
    assert_eq!(out[left], 15.0);
    // Straight to the right (-90°) hits at exactly 2 m.
    let down = ((-90f32 + 135.0) / (270.0 / 1079.0)).round() as usize;
    assert!((out[down] - 2.0).abs() < 0.01, "{}", out[down]);
}

#[test]
fn noise_is_bounded_seeded_and_clipped() {
    let p = LidarParams::default();
    let exact: Vec<f32> = (0..1080).map(|i| 0.1 + i as f32 * 0.02).collect();
    let noisy = |seed| {
        let mut v = exact.clone();
        p.apply_noise(&mut v, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        v
    };
    let a = noisy(1);
    assert_eq!(a, noisy(1));
    assert_ne!(a, noisy(2));
    for (n, e) in a.iter().zip(&exact) {
        assert!(*n >= p.range_min && *n <= p.range_max);
        let clipped = e.clamp(p.range_min, p.range_max);
        if *e > p.range_min / 0.97 && *e < p.range_max / 1.03 {
            assert!((n / clipped - 1.0).abs() <= p.noise + 1e-6);
        }
    }
}

// racecar_gym's layouts: `icra22` (`ScanLayout::RacecarGym`) and `master`.

/// racecar_gym `master`'s scan: icra22's rays, cast from the sensor, every range 0.25 m long.
fn racecar_gym_master() -> LidarParams {
    LidarParams {
        layout: ScanLayout::RacecarGymMaster,
        ..LidarParams::racecar_gym()
    }
}

#[test]
fn the_ros_layout_is_unchanged() {
    let p = LidarParams::default();
    assert_eq!(p.layout, ScanLayout::Ros);
    // The formula before the layouts existed, bit for bit.
    let increment = p.fov / 1079.0;
    assert_eq!(p.angle_min().to_bits(), (-0.5 * p.fov).to_bits());
    assert_eq!(p.angle_increment().to_bits(), increment.to_bits());
    for i in 0..1080 {
        let old = -0.5 * p.fov + i as f32 * increment;
        assert_eq!(p.ray_angle(i).to_bits(), old.to_bits(), "ray {i}");
    }
    assert_eq!(
        (p.cast_start(), p.range_offset(), p.no_hit_range()),
        (0.0, 0.0, 15.0)
    );
    let mut scan: Vec<f32> = (0..1080).map(|i| i as f32).collect();
    let before = scan.clone();
    p.to_ros_order(&mut scan);
    assert_eq!(scan, before);
}

#[test]
fn layouts_are_configured_in_snake_case() {
    let p: LidarParams = serde_json::from_str(r#"{"layout": "racecar_gym", "fov": 4.71}"#).unwrap();
    assert_eq!(p, LidarParams::racecar_gym());
    let p: LidarParams = serde_json::from_str(r#"{"layout": "racecar_gym_master"}"#).unwrap();
    assert_eq!(p.layout, ScanLayout::RacecarGymMaster);
    let json = serde_json::to_value(LidarParams::default()).unwrap();
    assert_eq!(json["layout"], "ros");
}

#[test]
fn racecar_gym_rays_start_on_the_left_and_run_clockwise() {
    let p = LidarParams::racecar_gym();
    assert_eq!(p.ray_angle(0), 2.36);
    assert_eq!(p.angle_min(), 2.36);
    assert!((p.angle_increment() + 4.71 / 1080.0).abs() < 1e-9);
    // 2.36 − 1079 · 4.71 / 1080: one increment short of −2.36, not symmetric.
    assert!(
        (p.ray_angle(1079) + 2.345_639).abs() < 1e-6,
        "{}",
        p.ray_angle(1079)
    );
    for i in 1..1080 {
        let step = p.ray_angle(i) - p.ray_angle(i - 1);
        assert!((step + 4.71 / 1080.0).abs() < 1e-6, "ray {i}");
    }
    // One wall 2 m to the car's right: the rays that see it are the last ones.
    let wall = vec![vec![
        Vec2::new(-10.0, -2.0),
        Vec2::new(10.0, -2.0),
        Vec2::new(10.0, -2.1),
        Vec2::new(-10.0, -2.1),
    ]];
    for params in [p.clone(), racecar_gym_master()] {
        let fast = SegmentCaster::new(params.clone(), &wall, None);
        let parry = ParryCaster::new(params.clone(), &wall);
        let (mut out, mut reference) = (vec![0.0; 1080], vec![0.0; 1080]);
        fast.scan(Vec2::ZERO, 0.0, &mut out, &mut CastScratch::default());
        parry.scan(Vec2::ZERO, 0.0, &mut reference);
        // What a range adds to the distance from the sensor: 0 (icra22) or 0.25 m (master).
        let offset = params.range_offset() - params.cast_start();
        for (i, (&r, &q)) in out.iter().zip(&reference).enumerate() {
            let sin = params.ray_angle(i).sin();
            if sin > 0.0 {
                assert_eq!(r, 15.25, "ray {i} looks left and hits nothing");
            } else if sin < -0.3 {
                assert!((r - offset - 2.0 / -sin).abs() < 1e-3, "ray {i}: {r}");
            }
            assert!((r - q).abs() < 1e-3, "ray {i}: {r} vs parry {q}");
        }
        assert_eq!(out[0], 15.25);
        assert!((out[1079] - offset - 2.0 / -p.ray_angle(1079).sin()).abs() < 1e-3);
        // About −90° (ray 901 is at −1.5697 rad): 2 m.
        assert!((out[901] - offset - 2.0).abs() < 1e-3, "{}", out[901]);
        // Reversed, the rays run counter-clockwise from the right, as ROS scans do.
        let mut ros = out.clone();
        params.to_ros_order(&mut ros);
        assert_eq!((ros[0], ros[1079]), (out[1079], 15.25));
    }
}

#[test]
fn racecar_gym_ranges_in_a_circular_room_match_the_closed_form() {
    let radius = 5.0;
    let room = vec![polygon(radius, 2000, Vec2::ZERO)];
    let (origin, yaw) = (Vec2::new(1.0, -0.5), 0.3);
    for p in [LidarParams::racecar_gym(), racecar_gym_master()] {
        let caster = SegmentCaster::new(p.clone(), &room, None);
        let mut out = vec![0.0; 1080];
        caster.scan(origin, yaw, &mut out, &mut CastScratch::default());
        for (i, &r) in out.iter().enumerate() {
            let (s, c) = (yaw + p.ray_angle(i)).sin_cos();
            let od = origin.dot(Vec2::new(c, s));
            let t = -od + (od * od - origin.length_squared() + radius * radius).sqrt();
            // icra22 reports the distance itself, master 0.25 m more.
            let expected = t + if p.layout == ScanLayout::RacecarGymMaster {
                0.25
            } else {
                0.0
            };
            assert!(
                (r - expected).abs() < 2e-3,
                "{:?} ray {i}: {r} vs {expected}",
                p.layout
            );
        }
    }
}

/// An 8 m square room around the origin with a 4 cm thick barrier `gap` m ahead of it (across
/// +x), and its drivable map (1 cm pixels) so that the caster culls back faces.
fn room_with_barrier(gap: f32) -> (Vec<Vec<Vec2>>, GridMap) {
    let rect = |x0: f32, y0: f32, x1: f32, y1: f32| {
        vec![
            Vec2::new(x0, y0),
            Vec2::new(x1, y0),
            Vec2::new(x1, y1),
            Vec2::new(x0, y1),
        ]
    };
    let walls = vec![rect(-4.0, -4.0, 4.0, 4.0), rect(gap, -1.0, gap + 0.04, 1.0)];
    let mut map = GridMap::new(1000, 1000, 0.01, Vec2::new(-5.0, -5.0));
    for row in 0..1000 {
        for col in 0..1000 {
            let q = map.pixel_to_world(row, col);
            let room = q.x.abs() < 4.0 && q.y.abs() < 4.0;
            let barrier = q.x > gap && q.x < gap + 0.04 && q.y.abs() < 1.0;
            map.data[row * 1000 + col] = u8::from(room && !barrier);
        }
    }
    (walls, map)
}

#[test]
fn racecar_gym_rays_do_not_see_walls_nearer_than_range_min() {
    let far_wall = 4.0;
    for gap in [0.2f32, 0.3] {
        let (walls, map) = room_with_barrier(gap);
        for p in [
            LidarParams::default(),
            LidarParams::racecar_gym(),
            racecar_gym_master(),
        ] {
            let culled = SegmentCaster::new(p.clone(), &walls, Some(&map));
            assert_eq!(culled.n_two_sided(), 0, "the map orients every segment");
            let two_sided = SegmentCaster::new(p.clone(), &walls, None);
            let parry = ParryCaster::new(p.clone(), &walls);
            let (mut a, mut b, mut c) = (vec![0.0; 1080], vec![0.0; 1080], vec![0.0; 1080]);
            let mut scratch = CastScratch::default();
            culled.scan(Vec2::ZERO, 0.0, &mut a, &mut scratch);
            two_sided.scan(Vec2::ZERO, 0.0, &mut b, &mut scratch);
            parry.scan(Vec2::ZERO, 0.0, &mut c);
            let seen = p.layout != ScanLayout::RacecarGym || gap > p.range_min;
            for i in 0..1080 {
                let label = format!("{:?}, barrier at {gap} m, ray {i}", p.layout);
                assert!((a[i] - b[i]).abs() < 1e-4, "{label}: {} vs {}", a[i], b[i]);
                assert!(
                    (a[i] - c[i]).abs() < 1e-4,
                    "{label}: {} vs parry {}",
                    a[i],
                    c[i]
                );
                // Rays within 0.2 rad of the heading start (at 0.25 m) beyond the barrier's back.
                let angle = p.ray_angle(i);
                if angle.abs() < 0.2 {
                    let wall = if seen { gap } else { far_wall };
                    let expected = p.range_offset() - p.cast_start() + wall / angle.cos();
                    assert!(
                        (a[i] - expected).abs() < 1e-4,
                        "{label}: {} vs {expected}",
                        a[i]
                    );
                }
            }
        }
    }
}

/// Poses 0.1 or 0.2 m from a wall on its drivable side, facing it more or less: where
/// racecar_gym's `icra22` rays pass walls nearer than 0.25 m.
fn near_wall_poses(track: &Track) -> Vec<(Vec2, f32)> {
    let mut poses = Vec::new();
    for wall in &track.walls {
        for j in (0..wall.len()).step_by((wall.len() / 40).max(1)) {
            let (a, b) = (wall[j], wall[(j + 1) % wall.len()]);
            if a.distance(b) < 0.2 {
                continue;
            }
            let (mid, normal) = (a.lerp(b, 0.5), (b - a).perp().normalize());
            let inside = |d: f32| track.drivable.is_drivable(mid + d * normal);
            let towards_track = match (inside(0.15), inside(-0.15)) {
                (true, false) => normal,
                (false, true) => -normal,
                _ => continue,
            };
            let k = poses.len() as f32;
            let distance = if poses.len() % 2 == 0 { 0.1 } else { 0.2 };
            let yaw = (-towards_track).to_angle() + 1.2 * (k * 1.7).sin();
            poses.push((mid + distance * towards_track, yaw));
        }
    }
    poses
}

/// Scans every pose with the fast caster (back faces culled, and two-sided) and with parry,
/// checks that culling changes nothing, and returns the share of rays that agree with parry.
fn share_agreeing_with_parry(p: &LidarParams, track: &Track, poses: &[(Vec2, f32)]) -> f64 {
    let fast = SegmentCaster::new(p.clone(), &track.walls, Some(&track.drivable));
    let two_sided = SegmentCaster::new(p.clone(), &track.walls, None);
    let parry = ParryCaster::new(p.clone(), &track.walls);
    let n = p.n_rays;
    let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut scratch = CastScratch::default();
    let mut agree = 0usize;
    for &(pos, yaw) in poses {
        fast.scan(pos, yaw, &mut a, &mut scratch);
        two_sided.scan(pos, yaw, &mut c, &mut scratch);
        parry.scan(pos, yaw, &mut b);
        let worst = worst_gap(&a, &c);
        assert!(worst < 1e-3, "{:?} at {pos}: {worst}", p.layout);
        agree += count_within_1mm(&a, &b);
    }
    agree as f64 / (poses.len() * n) as f64
}

#[test]
fn racecar_gym_layouts_agree_with_parry_on_the_shipped_tracks() {
    for name in ["austria", "columbia", "treitlstrasse"] {
        let track = Track::load(name).unwrap();
        let cl = &track.centreline;
        let mut poses: Vec<_> = (0..40)
            .map(|k| {
                let s = k as f32 / 40.0 * cl.length;
                (
                    cl.point_at(s),
                    cl.heading_at(s) + 0.4 * (k as f32 * 1.7).sin(),
                )
            })
            .collect();
        let near = near_wall_poses(&track);
        assert!(near.len() >= 20, "{name}: {} poses near walls", near.len());
        poses.extend_from_slice(&near);
        for p in [LidarParams::racecar_gym(), racecar_gym_master()] {
            let share = share_agreeing_with_parry(&p, &track, &poses);
            // As in the ROS layout, parry misses the odd ray through a polyline vertex.
            assert!(share > 0.999, "{name}, {:?}: {share}", p.layout);
        }
        // The poses near walls do test the near cut: master's rays (cast from the sensor,
        // 0.25 m added) find thousands of walls nearer than 0.25 m.
        let master = ParryCaster::new(racecar_gym_master(), &track.walls);
        let mut r = vec![0.0; 1080];
        let near_hits: usize = near
            .iter()
            .map(|&(pos, yaw)| {
                master.scan(pos, yaw, &mut r);
                r.iter().filter(|&&x| x < 0.5).count()
            })
            .sum();
        assert!(near_hits > 1000, "{name}: {near_hits} rays");
    }
}

#[test]
fn racecar_gym_misses_are_clipped_after_the_noise() {
    let p = LidarParams::racecar_gym();
    let mut scan = vec![p.no_hit_range(); 2000];
    p.apply_noise(&mut scan, &mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
    assert!(scan.iter().all(|&r| (15.25 * 0.97..=15.0).contains(&r)));
    assert!(scan.contains(&15.0) && scan.iter().any(|&r| r < 15.0));
}
