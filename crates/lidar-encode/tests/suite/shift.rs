//! The shift property (the paper's eq. 5): turning the sensor by k column widths moves the
//! polar bar chart by exactly k columns.
//!
//! Turning the car left (counter-clockwise) by `k` columns' worth of rays moves what ray `i`
//! saw to ray `i - k * rays_per_column`, which is `k` columns further right in the chart.

use lidar_encode::{PolarBarChart, PolarBarChartParams, ScanGeometry};

use crate::common::{circular_room_scan, full_circle, random_scan, Rng};

const W: usize = 64;
const H: usize = 64;

fn encode(chart: &PolarBarChart, scan: &[f32]) -> Vec<u8> {
    let mut image = vec![0u8; W * H];
    chart.encode(scan, &mut image).unwrap();
    image
}

fn column(image: &[u8], col: usize) -> Vec<u8> {
    (0..H).map(|r| image[r * W + col]).collect()
}

fn both_edges() -> [PolarBarChartParams; 2] {
    [PolarBarChartParams::default(), PolarBarChartParams::agent()]
}

#[test]
fn rolling_a_full_circle_scan_rolls_the_chart() {
    let rays_per_col = 17;
    let geometry = full_circle(W * rays_per_col);
    let mut rng = Rng::seed(11);
    let scan = random_scan(&geometry, &mut rng);
    for params in both_edges() {
        let chart = PolarBarChart::new(geometry, params).unwrap();
        let base = encode(&chart, &scan);
        for k in [1, 2, 5, 31, 63] {
            let n = geometry.n_rays;
            let rolled: Vec<f32> = (0..n).map(|i| scan[(i + k * rays_per_col) % n]).collect();
            let shifted = encode(&chart, &rolled);
            for c in 0..W {
                assert_eq!(
                    column(&shifted, c),
                    column(&base, (c + W - k) % W),
                    "k {k} col {c}"
                );
            }
        }
    }
}

#[test]
fn shifting_a_270_degree_scan_shifts_the_overlapping_columns() {
    let rays_per_col = 17;
    let geometry =
        ScanGeometry::from_fov(W * rays_per_col, 1.5 * core::f32::consts::PI, 0.25, 15.0);
    let mut rng = Rng::seed(12);
    let scan = random_scan(&geometry, &mut rng);
    let chart = PolarBarChart::new(geometry, PolarBarChartParams::agent()).unwrap();
    let base = encode(&chart, &scan);
    for k in [1, 3, 10] {
        // Rays entering the field of view on the left are new (here: random).
        let n = geometry.n_rays;
        let shifted_scan: Vec<f32> = (0..n)
            .map(|i| {
                scan.get(i + k * rays_per_col)
                    .copied()
                    .unwrap_or_else(|| rng.uniform(0.25, 15.0))
            })
            .collect();
        let shifted = encode(&chart, &shifted_scan);
        for c in k..W {
            assert_eq!(column(&shifted, c), column(&base, c - k), "k {k} col {c}");
        }
    }
}

#[test]
fn turning_in_a_circular_room_shifts_the_chart() {
    let rays_per_col = 17;
    let n = W * rays_per_col;
    let geometries = [
        full_circle(n),
        ScanGeometry::from_fov(n, 1.5 * core::f32::consts::PI, 0.25, 15.0),
    ];
    // Off centre, so the scan is far from constant: the near wall is 2 m away, the far one 8 m.
    let (x, y, yaw, radius) = (2.4, -1.8, 0.3, 5.0);
    for geometry in geometries {
        let full = geometry.angle_increment * n as f32 > 6.0;
        let column_width = f64::from(geometry.angle_increment) * rays_per_col as f64;
        for params in both_edges() {
            let chart = PolarBarChart::new(geometry, params).unwrap();
            let base = encode(&chart, &circular_room_scan(&geometry, (x, y, yaw), radius));
            for k in [1usize, 4, 20] {
                let turned_yaw = yaw + k as f64 * column_width;
                let turned = encode(
                    &chart,
                    &circular_room_scan(&geometry, (x, y, turned_yaw), radius),
                );
                let first = if full { 0 } else { k };
                for c in first..W {
                    assert_eq!(
                        column(&turned, c),
                        column(&base, (c + W - k) % W),
                        "full {full} k {k} col {c}"
                    );
                }
                // The chart really changed (the scene is not symmetric about the sensor).
                assert_ne!(turned, base);
            }
        }
    }
}

#[test]
fn a_centred_circular_room_gives_equal_bars() {
    let chart =
        PolarBarChart::new(ScanGeometry::default(), PolarBarChartParams::default()).unwrap();
    let image = encode(
        &chart,
        &circular_room_scan(chart.geometry(), (0.0, 0.0, 1.0), 6.0),
    );
    // 6 m is 25.6 px: 26 full rows in every column.
    for c in 0..W {
        let col = column(&image, c);
        assert!(col[H - 26..].iter().all(|&p| p == 255) && col[..H - 26].iter().all(|&p| p == 0));
    }
}
