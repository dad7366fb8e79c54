//! Scan geometry conventions and the distance scales.

use lidar_encode::{DistanceScale, PolarBarChartParams, ScanGeometry, ScanStats};

#[test]
fn default_geometry_is_the_f1tenth_hokuyo() {
    let g = ScanGeometry::default();
    assert_eq!(g.n_rays, 1080);
    assert!((g.angle_min + 2.356_194).abs() < 1e-6);
    assert!((g.angle_max() - 2.356_194).abs() < 1e-5);
    assert!((g.angle_increment - 4.712_389 / 1079.0).abs() < 1e-9);
    assert_eq!((g.range_min, g.range_max), (0.25, 15.0));
    // Ray 0 is the car's right end, counter-clockwise from there.
    assert!(g.ray_angle(0) < 0.0 && g.ray_angle(1079) > 0.0);
    assert!(g.validate().is_ok());
}

#[test]
fn clean_scan_reads_no_returns_as_range_max() {
    let g = ScanGeometry::from_fov(5, 1.0, 0.25, 15.0);
    let mut out = [0.0; 5];
    let stats = g
        .clean_scan(&[f32::NAN, 20.0, -0.0, 0.1, f32::NEG_INFINITY], &mut out)
        .unwrap();
    assert_eq!(stats, ScanStats { n_no_return: 2 });
    assert_eq!(out, [15.0, 15.0, 0.0, 0.1, 15.0]);
    assert_eq!(
        g.check_scan(&[1.0, f32::INFINITY, 2.0, 3.0, 4.0])
            .unwrap()
            .n_no_return,
        1
    );
}

#[test]
fn distance_scales_invert() {
    let scales = [
        DistanceScale::Linear,
        DistanceScale::Sqrt,
        DistanceScale::Log { knee: 1.5 },
    ];
    for scale in scales {
        assert_eq!(scale.to_unit(0.0, 15.0), 0.0);
        assert!((scale.to_unit(15.0, 15.0) - 1.0).abs() < 1e-6);
        for i in 0..=30 {
            let r = i as f32 * 0.5;
            let back = scale.from_unit(scale.to_unit(r, 15.0), 15.0);
            assert!((back - r).abs() < 1e-4, "{scale:?} {r} {back}");
        }
    }
    // Sqrt and log give near distances more rows than linear.
    assert!(DistanceScale::Sqrt.to_unit(1.0, 15.0) > DistanceScale::Linear.to_unit(1.0, 15.0));
    let agent = PolarBarChartParams::agent();
    assert_eq!(
        (agent.width, agent.height, agent.max_distance),
        (64, 64, 15.0)
    );
    assert_eq!(agent.frame_len(), 4096);
}
