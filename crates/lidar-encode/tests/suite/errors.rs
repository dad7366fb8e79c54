//! Bad input gives a clear error, never a panic; sensor no-returns are counted, not errors.

use lidar_encode::{
    encode_scans, EncodeError, LidarImage, LidarImageParams, MapView, OccupancyGrid,
    OccupancyParams, Par, PolarBarChart, PolarBarChartParams, Pose, Sampling, ScanGeometry,
    ScanVector,
};

fn encoders() -> (PolarBarChart, LidarImage, ScanVector) {
    let g = ScanGeometry::default();
    (
        PolarBarChart::new(g, PolarBarChartParams::default()).unwrap(),
        LidarImage::new(g, LidarImageParams::default()).unwrap(),
        ScanVector::new(g).unwrap(),
    )
}

#[test]
fn wrong_scan_length_is_an_error() {
    let (chart, image, vector) = encoders();
    let scan = vec![1.0; 1079];
    let error = EncodeError::ScanLength {
        expected: 1080,
        actual: 1079,
    };
    let expected = Err(error.clone());
    assert_eq!(chart.encode(&scan, &mut [0u8; 4096]), expected);
    assert_eq!(image.encode(&scan, &mut [0u8; 4096]), expected);
    assert_eq!(vector.encode(&scan, &mut [0.0; 1080]), expected);
    assert_eq!(chart.pool_columns(&scan, &mut [0.0; 64]), expected);
    let message = error.to_string();
    assert!(
        message.contains("1079") && message.contains("1080"),
        "{message}"
    );
}

#[test]
fn negative_range_is_an_error_naming_the_ray() {
    let (chart, image, vector) = encoders();
    let mut scan = vec![1.0; 1080];
    scan[77] = -0.5;
    let expected = Err(EncodeError::NegativeRange {
        index: 77,
        value: -0.5,
    });
    assert_eq!(chart.encode(&scan, &mut [0u8; 4096]), expected);
    assert_eq!(image.encode(&scan, &mut [0.0f32; 4096]), expected);
    assert_eq!(vector.encode(&scan, &mut [0.0; 1080]), expected);
}

#[test]
fn nan_and_inf_are_counted_no_returns() {
    let (chart, image, vector) = encoders();
    let mut scan = vec![2.0; 1080];
    scan[0] = f32::NAN;
    scan[1] = f32::INFINITY;
    scan[1079] = f32::NEG_INFINITY;
    assert_eq!(
        chart.encode(&scan, &mut [0u8; 4096]).unwrap().n_no_return,
        3
    );
    assert_eq!(
        image.encode(&scan, &mut [0u8; 4096]).unwrap().n_no_return,
        3
    );
    let mut v = [0.0; 1080];
    assert_eq!(vector.encode(&scan, &mut v).unwrap().n_no_return, 3);
    assert_eq!((v[0], v[1], v[1079]), (0.5, 0.5, 0.5));
    // In the chart, a no-return column is only as short as its other rays (min pooling).
    let mut ranges = [0.0; 64];
    chart.pool_columns(&scan, &mut ranges).unwrap();
    assert!(ranges.iter().all(|&r| r == 2.0));
}

#[test]
fn zero_size_images_and_empty_geometries_are_errors() {
    let g = ScanGeometry::default();
    for (width, height, what) in [
        (0, 64, "polar bar chart width"),
        (64, 0, "polar bar chart height"),
    ] {
        let params = PolarBarChartParams {
            width,
            height,
            ..PolarBarChartParams::default()
        };
        assert_eq!(
            PolarBarChart::new(g, params).unwrap_err(),
            EncodeError::ZeroSize { what }
        );
    }
    let lidar = LidarImageParams {
        size: 0,
        ..LidarImageParams::default()
    };
    assert!(matches!(
        LidarImage::new(g, lidar),
        Err(EncodeError::ZeroSize { .. })
    ));
    let occ = OccupancyParams {
        size: 0,
        ..OccupancyParams::default()
    };
    assert!(matches!(
        OccupancyGrid::new(occ),
        Err(EncodeError::ZeroSize { .. })
    ));
    let empty = ScanGeometry { n_rays: 0, ..g };
    assert!(matches!(
        ScanVector::new(empty),
        Err(EncodeError::ZeroSize { .. })
    ));
    assert!(matches!(
        MapView::new(&[], 0, 5, 0.05, (0.0, 0.0)),
        Err(EncodeError::ZeroSize { .. })
    ));
}

#[test]
fn invalid_parameters_are_errors() {
    let g = ScanGeometry::default();
    let bad_chart = [
        PolarBarChartParams {
            width: 2000,
            ..PolarBarChartParams::default()
        },
        PolarBarChartParams {
            max_distance: f32::NAN,
            ..PolarBarChartParams::default()
        },
        PolarBarChartParams {
            scale: lidar_encode::DistanceScale::Log { knee: 0.0 },
            ..PolarBarChartParams::default()
        },
    ];
    for params in bad_chart {
        let err = PolarBarChart::new(g, params).unwrap_err();
        assert!(matches!(err, EncodeError::InvalidParameter { .. }), "{err}");
    }
    let bad_geometry = ScanGeometry {
        range_max: -1.0,
        ..g
    };
    assert!(ScanVector::new(bad_geometry).is_err());
    let occ = OccupancyParams {
        sampling: Sampling::Area { n: 0 },
        ..OccupancyParams::default()
    };
    assert!(OccupancyGrid::new(occ).is_err());
    assert!(MapView::new(&[0; 10], 5, 2, 0.0, (0.0, 0.0)).is_err());
}

#[test]
fn wrong_buffer_lengths_are_errors() {
    let (chart, image, vector) = encoders();
    let scan = vec![1.0; 1080];
    assert!(matches!(
        chart.encode(&scan, &mut [0u8; 4095]),
        Err(EncodeError::BufferLength {
            expected: 4096,
            actual: 4095,
            ..
        })
    ));
    assert!(image.encode(&scan, &mut [0u8; 10]).is_err());
    assert!(vector.encode(&scan, &mut [0.0; 1081]).is_err());
    assert!(vector.decode(&[0.0; 3], &mut [0.0; 1080]).is_err());
    assert!(chart.decode(&[0u8; 4096], &mut [0.0; 63]).is_err());
    assert!(chart.draw_columns(&[0.0; 64], &mut [0u8; 64]).is_err());
    assert!(matches!(
        MapView::new(&[0; 9], 5, 2, 0.05, (0.0, 0.0)),
        Err(EncodeError::BufferLength {
            expected: 10,
            actual: 9,
            ..
        })
    ));
    let data = [1u8; 4];
    let map = MapView::new(&data, 2, 2, 0.05, (0.0, 0.0)).unwrap();
    let grid = OccupancyGrid::new(OccupancyParams::default()).unwrap();
    assert!(grid.encode(&map, Pose::default(), &mut [0u8; 1]).is_err());
    assert!(grid
        .encode(&map, Pose::new(f32::NAN, 0.0, 0.0), &mut [0u8; 4096])
        .is_err());
}

#[test]
fn batch_errors_name_the_frame() {
    let (chart, _, _) = encoders();
    let mut scans = vec![1.0; 1080 * 100];
    scans[1080 * 70 + 5] = -1.0;
    let mut out = vec![0u8; 4096 * 100];
    for par in [Par::Seq, Par::Rayon] {
        let err = encode_scans(&chart, &scans, &mut out, par).unwrap_err();
        assert_eq!(
            err,
            EncodeError::InFrame {
                frame: 70,
                error: Box::new(EncodeError::NegativeRange {
                    index: 5,
                    value: -1.0
                })
            }
        );
        assert!(err.to_string().starts_with("frame 70: ray 5"), "{err}");
        assert!(std::error::Error::source(&err).is_some());
    }
    // Half a scan, or too small an output, is rejected before any work.
    assert!(encode_scans(&chart, &scans[..540], &mut out, Par::Seq).is_err());
    assert!(encode_scans(&chart, &scans, &mut out[..4096], Par::Seq).is_err());
}
