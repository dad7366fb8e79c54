//! The rasterised LiDAR point image.

use lidar_encode::{LidarImage, LidarImageParams, ScanGeometry};

use crate::common::circular_room_scan;

#[test]
fn a_return_is_drawn_where_it_hit() {
    // 1081 rays over 270°: ray 540 points straight ahead, ray 880 to the left (+85°).
    let geometry = ScanGeometry::from_fov(1081, 1.5 * core::f32::consts::PI, 0.25, 15.0);
    let enc = LidarImage::new(geometry, LidarImageParams::default()).unwrap();
    let mut scan = vec![f32::NAN; 1081];
    scan[540] = 5.0;
    scan[880] = 7.0;
    let mut image = vec![0u8; 64 * 64];
    let stats = enc.encode(&scan, &mut image).unwrap();
    assert_eq!(stats.n_no_return, 1079);
    let pixel = 30.0 / 64.0;
    // Ahead: above the centre, in the centre column; left: left of the centre, a bit ahead.
    let ahead = ((32.0 - 5.0 / pixel) as usize, 32);
    let (s, c) = 85.0f32.to_radians().sin_cos();
    let left = (
        (32.0 - 7.0 * c / pixel) as usize,
        (32.0 - 7.0 * s / pixel) as usize,
    );
    assert_eq!(left, (30, 17));
    let set: Vec<(usize, usize)> = (0..4096)
        .filter(|&i| image[i] == 255)
        .map(|i| (i / 64, i % 64))
        .collect();
    assert_eq!(set, vec![ahead, left]);
}

#[test]
fn a_centred_circular_room_is_a_ring() {
    let geometry = ScanGeometry::default();
    let params = LidarImageParams::default();
    let enc = LidarImage::new(geometry, params).unwrap();
    let scan = circular_room_scan(&geometry, (0.0, 0.0, 0.0), 10.0);
    let mut image = vec![0.0f32; 64 * 64];
    enc.encode(&scan, &mut image).unwrap();
    let pixel = 30.0 / 64.0;
    let mut n_set = 0;
    for (i, &v) in image.iter().enumerate() {
        if v == 1.0 {
            n_set += 1;
            let (r, c) = ((i / 64) as f32 + 0.5, (i % 64) as f32 + 0.5);
            let dist = ((r - 32.0).powi(2) + (c - 32.0).powi(2)).sqrt() * pixel;
            assert!((dist - 10.0).abs() < pixel, "{dist}");
        }
    }
    assert!(n_set > 80, "{n_set}");
    // Nothing behind the car, outside the 270° field of view.
    assert!((40..64).all(|r| image[r * 64 + 32] == 0.0));
}

#[test]
fn max_range_rays_are_drawn_only_on_request() {
    let geometry = ScanGeometry::default();
    let scan = vec![15.0; 1080];
    let mut image = vec![0u8; 64 * 64];
    let enc = LidarImage::new(geometry, LidarImageParams::default()).unwrap();
    enc.encode(&scan, &mut image).unwrap();
    assert!(image.iter().all(|&p| p == 0));
    let params = LidarImageParams {
        draw_max_range: true,
        ..LidarImageParams::default()
    };
    let enc = LidarImage::new(geometry, params).unwrap();
    enc.encode(&scan, &mut image).unwrap();
    assert!(image.iter().filter(|&&p| p == 255).count() > 100);
}
