//! Batch encoding: sequential and parallel give the same frames as one-by-one encoding.

use lidar_encode::{
    decode_polar_batch, encode_occupancy_batch, encode_scans, LidarImage, LidarImageParams,
    MapView, OccupancyGrid, OccupancyParams, Par, PolarBarChart, PolarBarChartParams, Pose,
    ScanEncoder, ScanGeometry, ScanVector,
};

use crate::common::{random_scan, Rng};

const N: usize = 150;

fn scans(geometry: &ScanGeometry) -> Vec<f32> {
    let mut rng = Rng::seed(21);
    let mut all: Vec<f32> = (0..N)
        .flat_map(|_| random_scan(geometry, &mut rng))
        .collect();
    all[1080 * 3] = f32::NAN;
    all[1080 * 120 + 9] = f32::INFINITY;
    all
}

fn check<T, E>(encoder: &E)
where
    T: Copy + Default + Send + PartialEq + core::fmt::Debug,
    E: ScanEncoder<T>,
{
    let scans = scans(&ScanGeometry::default());
    let len = encoder.frame_len();
    let mut one_by_one = vec![T::default(); N * len];
    for (scan, out) in scans.chunks(1080).zip(one_by_one.chunks_mut(len)) {
        encoder.encode_frame(scan, out).unwrap();
    }
    for par in [Par::Seq, Par::Rayon, Par::Auto] {
        let mut out = vec![T::default(); N * len];
        let stats = encode_scans(encoder, &scans, &mut out, par).unwrap();
        assert_eq!(stats.n_no_return, 2);
        assert!(out == one_by_one, "{par:?}");
    }
}

#[test]
fn batches_match_single_frames() {
    let g = ScanGeometry::default();
    let chart = PolarBarChart::new(g, PolarBarChartParams::agent()).unwrap();
    check::<u8, _>(&chart);
    check::<f32, _>(&chart);
    check::<u8, _>(&LidarImage::new(g, LidarImageParams::default()).unwrap());
    check::<f32, _>(&ScanVector::new(g).unwrap());
    assert_eq!(
        encode_scans::<u8, _>(&chart, &[], &mut [], Par::Auto),
        Ok(Default::default())
    );
}

#[test]
fn polar_batch_decodes_every_frame() {
    let g = ScanGeometry::default();
    let chart = PolarBarChart::new(g, PolarBarChartParams::agent()).unwrap();
    let scans = scans(&g);
    let mut images = vec![0u8; N * 4096];
    encode_scans(&chart, &scans, &mut images, Par::Auto).unwrap();
    let mut decoded = vec![0.0; N * 64];
    decode_polar_batch(&chart, &images, &mut decoded, Par::Auto).unwrap();
    let mut pooled = vec![0.0; 64];
    for (scan, ranges) in scans.chunks(1080).zip(decoded.chunks(64)) {
        chart.pool_columns(scan, &mut pooled).unwrap();
        assert!(pooled.iter().zip(ranges).all(|(p, d)| (p - d).abs() < 0.01));
    }
}

#[test]
fn occupancy_batch_matches_single_frames() {
    let n = 200;
    let data: Vec<u8> = (0..n * n)
        .map(|i| ((i / n + i % n) % 7 < 4) as u8)
        .collect();
    let map = MapView::new(&data, n, n, 0.05, (-5.0, -5.0)).unwrap();
    let grid = OccupancyGrid::new(OccupancyParams::default()).unwrap();
    let mut rng = Rng::seed(2);
    let poses: Vec<Pose> = (0..100)
        .map(|_| {
            Pose::new(
                rng.uniform(-4.0, 4.0),
                rng.uniform(-4.0, 4.0),
                rng.uniform(-3.0, 3.0),
            )
        })
        .collect();
    let mut single = vec![0u8; 100 * 4096];
    for (&pose, out) in poses.iter().zip(single.chunks_mut(4096)) {
        grid.encode(&map, pose, out).unwrap();
    }
    for par in [Par::Seq, Par::Rayon] {
        let mut out = vec![0u8; 100 * 4096];
        encode_occupancy_batch(&grid, &map, &poses, &mut out, par).unwrap();
        assert!(out == single);
    }
}
