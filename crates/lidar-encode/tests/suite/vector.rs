//! The normalised scan vector.

use lidar_encode::{ScanGeometry, ScanVector};

use crate::common::{random_scan, Rng};

#[test]
fn decode_inverts_encode_within_f32() {
    let geometry = ScanGeometry::default();
    let enc = ScanVector::new(geometry).unwrap();
    let mut rng = Rng::seed(0);
    let (mut v, mut back) = (vec![0.0; 1080], vec![0.0; 1080]);
    for _ in 0..20 {
        let scan = random_scan(&geometry, &mut rng);
        let stats = enc.encode(&scan, &mut v).unwrap();
        assert_eq!(stats.n_no_return, 0);
        enc.decode(&v, &mut back).unwrap();
        for (r, b) in scan.iter().zip(&back) {
            // A few ulps of the largest range.
            assert!((r - b).abs() <= 4.0 * f32::EPSILON * 15.0, "{r} vs {b}");
        }
    }
}

#[test]
fn encode_is_range_over_15_minus_half() {
    let geometry = ScanGeometry::from_fov(6, 1.0, 0.25, 15.0);
    let enc = ScanVector::new(geometry).unwrap();
    let scan = [0.0, 7.5, 15.0, f32::NAN, f32::INFINITY, 40.0];
    let mut v = [0.0; 6];
    let stats = enc.encode(&scan, &mut v).unwrap();
    assert_eq!(stats.n_no_return, 2);
    assert_eq!(v, [-0.5, 0.0, 0.5, 0.5, 0.5, 0.5]);
}
