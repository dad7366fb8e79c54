//! The Cartesian polar bar chart: layout, pooling and range recovery.

use lidar_encode::{
    BarEdge, DistanceScale, Pixel, PolarBarChart, PolarBarChartParams, Pooling, ScanGeometry,
};

use crate::common::{random_scan, Rng};

const SCALES: [DistanceScale; 3] = [
    DistanceScale::Linear,
    DistanceScale::Sqrt,
    DistanceScale::Log { knee: 2.0 },
];
const POOLINGS: [Pooling; 3] = [Pooling::Min, Pooling::Mean, Pooling::Max];

fn chart(params: PolarBarChartParams) -> PolarBarChart {
    PolarBarChart::new(ScanGeometry::default(), params).unwrap()
}

/// Encodes random scans and checks that every decoded column lies within `tol` pixels (in the
/// chart's height units) of the pooled range.
fn check_recovery<T: Pixel + Default>(params: PolarBarChartParams, tol: f32) {
    let chart = chart(params);
    let (w, h, max_d) = (params.width, params.height, params.max_distance);
    let mut rng = Rng::seed(7);
    let mut image = vec![T::default(); chart.frame_len()];
    let (mut pooled, mut decoded) = (vec![0.0; w], vec![0.0; w]);
    for _ in 0..10 {
        let scan = random_scan(chart.geometry(), &mut rng);
        chart.encode(&scan, &mut image).unwrap();
        chart.pool_columns(&scan, &mut pooled).unwrap();
        chart.decode(&image, &mut decoded).unwrap();
        for (p, d) in pooled.iter().zip(&decoded) {
            let err_px = (params.scale.to_unit(*p, max_d) - params.scale.to_unit(*d, max_d)).abs()
                * h as f32;
            assert!(err_px <= tol, "{params:?}: pooled {p} m, decoded {d} m");
        }
    }
}

#[test]
fn hard_edge_recovers_pooled_range_within_half_a_pixel() {
    for scale in SCALES {
        for pooling in POOLINGS {
            for (width, height) in [(64, 64), (32, 48), (90, 16)] {
                let params = PolarBarChartParams {
                    width,
                    height,
                    scale,
                    pooling,
                    ..PolarBarChartParams::default()
                };
                check_recovery::<u8>(params, 0.5 + 1e-4);
                check_recovery::<f32>(params, 0.5 + 1e-4);
            }
        }
    }
}

#[test]
fn anti_aliased_edge_recovers_range_to_a_grey_level() {
    for scale in SCALES {
        let params = PolarBarChartParams {
            scale,
            ..PolarBarChartParams::agent()
        };
        check_recovery::<u8>(params, 0.5 / 255.0 + 1e-4);
        check_recovery::<f32>(params, 1e-4);
    }
}

#[test]
fn columns_partition_the_rays_left_to_right() {
    let chart = chart(PolarBarChartParams::default());
    let n = chart.geometry().n_rays;
    // Column 0 ends with the last ray (+135°, the car's left); the last column starts at ray 0.
    assert_eq!(chart.column_rays(0).end, n);
    assert_eq!(chart.column_rays(63).start, 0);
    for col in 0..63 {
        assert_eq!(chart.column_rays(col).start, chart.column_rays(col + 1).end);
        let len = chart.column_rays(col).len();
        assert!(len == 16 || len == 17, "column {col} has {len} rays");
        assert!(chart.column_angle(col) > chart.column_angle(col + 1));
    }
    assert!((chart.column_angle(0) - 2.3).abs() < 0.05);
    assert!((chart.column_angle(63) + 2.3).abs() < 0.05);
}

#[test]
fn image_layout_far_at_top_left_at_left() {
    let chart = chart(PolarBarChartParams::default());
    // Open space (15 m) everywhere except an obstacle 1.5 m away on the far left.
    let mut scan = vec![15.0; 1080];
    scan[1075] = 1.5;
    let mut image = vec![0u8; 4096];
    chart.encode(&scan, &mut image).unwrap();
    let column = |c: usize| (0..64).map(|r| image[r * 64 + c]).collect::<Vec<_>>();
    // 1.5 m is 6.4 px: the six bottom rows of column 0 are full.
    let col0 = column(0);
    assert!(col0[58..].iter().all(|&p| p == 255));
    assert!(col0[..58].iter().all(|&p| p == 0));
    // Every other column is full to the top.
    assert!((1..64).all(|c| column(c).iter().all(|&p| p == 255)));
}

#[test]
fn min_pooling_keeps_a_single_ray_obstacle() {
    let mut scan = vec![10.0; 1080];
    scan[540] = 2.0;
    let mut ranges = vec![0.0; 64];
    for (pooling, expected) in [(Pooling::Min, 2.0), (Pooling::Max, 10.0)] {
        let c = chart(PolarBarChartParams {
            pooling,
            ..PolarBarChartParams::default()
        });
        c.pool_columns(&scan, &mut ranges).unwrap();
        let col = (0..64)
            .find(|&c2| c.column_rays(c2).contains(&540))
            .unwrap();
        assert_eq!(ranges[col], expected);
    }
}

#[test]
fn drawing_pooled_columns_equals_encoding_and_f32_matches_u8() {
    let mut rng = Rng::seed(3);
    for edge in [BarEdge::Hard, BarEdge::AntiAliased] {
        let c = chart(PolarBarChartParams {
            edge,
            ..PolarBarChartParams::default()
        });
        let scan = random_scan(c.geometry(), &mut rng);
        let (mut a, mut b, mut f) = (vec![0u8; 4096], vec![0u8; 4096], vec![0.0f32; 4096]);
        let mut ranges = vec![0.0; 64];
        c.encode(&scan, &mut a).unwrap();
        c.pool_columns(&scan, &mut ranges).unwrap();
        c.draw_columns(&ranges, &mut b).unwrap();
        assert_eq!(a, b);
        c.encode(&scan, &mut f).unwrap();
        assert!(a.iter().zip(&f).all(|(&q, &x)| q == u8::from_unit(x)));
    }
}

#[test]
fn anti_aliased_image_changes_smoothly_with_range() {
    let c = chart(PolarBarChartParams::agent());
    let mut image = vec![0.0f32; 4096];
    let mut previous: Option<f32> = None;
    // Bars grow by 1/10 px a step: the total mass must grow by exactly that much each time.
    for step in 0..50 {
        let r = 5.0 + step as f32 * (15.0 / 64.0) * 0.1;
        c.encode(&vec![r; 1080], &mut image).unwrap();
        let mass: f32 = image.iter().sum::<f32>() / 64.0;
        if let Some(p) = previous {
            assert!((mass - p - 0.1).abs() < 1e-3, "step {step}: {p} -> {mass}");
        }
        previous = Some(mass);
    }
}

#[test]
fn ranges_beyond_max_distance_fill_the_column() {
    let c = chart(PolarBarChartParams {
        max_distance: 5.0,
        ..PolarBarChartParams::default()
    });
    let mut image = vec![0u8; 4096];
    c.encode(&vec![12.0; 1080], &mut image).unwrap();
    assert!(image.iter().all(|&p| p == 255));
    c.encode(&vec![0.0; 1080], &mut image).unwrap();
    assert!(image.iter().all(|&p| p == 0));
}
