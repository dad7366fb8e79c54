//! The LiDAR: the fast caster against parry's ray casts and against closed forms.

use racing_sim::glam::Vec2;
use racing_sim::lidar::{CastScratch, LidarParams, ParryCaster, SegmentCaster};
use racing_sim::Track;
use rand::SeedableRng;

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
            let worst = a
                .iter()
                .zip(&c)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(worst < 1e-3, "{name} at s = {s}: {worst}");
            total += a.len();
            agree += a
                .iter()
                .zip(&b)
                .filter(|(x, y)| (*x - *y).abs() < 1e-3)
                .count();
        }
        // parry occasionally misses a ray that passes exactly through a polyline vertex.
        assert!(
            agree as f64 / total as f64 > 0.999,
            "{name}: {agree}/{total}"
        );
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
