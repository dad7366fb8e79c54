use std::path::PathBuf;

use super::*;

/// A fresh directory per test: tests run in parallel threads of one process.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("eval-plot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn point(step: u64, progress: f32) -> CurvePoint {
    CurvePoint { step, progress }
}

fn synthetic_chart() -> Chart {
    let styles = [
        ("lidar", Dash::Dotted),
        ("lidaroccupancy", Dash::Dashed),
        ("polarbarchart", Dash::Solid),
    ];
    let series = styles
        .iter()
        .enumerate()
        .map(|(i, (label, dash))| Series {
            label: label.to_string(),
            points: (0..50)
                .map(|k| {
                    let x = k as f64 * 20_000.0;
                    (x, (1.0 + i as f64) * (1.0 - (-x / 3e5).exp()))
                })
                .collect(),
            style: LineStyle {
                color: i,
                dash: *dash,
            },
        })
        .collect();
    Chart {
        title: "Figure 4: Austria".into(),
        panels: vec![
            Panel {
                title: "reward loss".into(),
                x_label: "env steps".into(),
                y_label: "loss".into(),
                series: vec![],
                vlines: vec![],
                bands: vec![],
            },
            Panel {
                title: "progress".into(),
                x_label: "env steps".into(),
                y_label: "progress".into(),
                series,
                vlines: vec![],
                bands: vec![],
            },
        ],
    }
}

#[test]
fn writes_svg_and_png_with_labels() {
    let dir = temp_dir("both");
    let files = write(
        &synthetic_chart(),
        &dir.join("fig4"),
        &[Format::Svg, Format::Png],
    )
    .unwrap();
    assert_eq!(files, [dir.join("fig4.svg"), dir.join("fig4.png")]);
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
    for text in [
        "polarbarchart",
        "lidaroccupancy",
        "Figure 4: Austria",
        "no data",
        "env steps",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    // The x axis is labelled in steps: 1M = 50 points x 20k.
    assert!(svg.contains("1M") || svg.contains("800k"), "no step labels");
    let png = std::fs::read(&files[1]).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        png.len() > 10_000,
        "PNG of {} bytes is too small",
        png.len()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_chart_of_made_up_data_says_so_in_its_title() {
    let dir = temp_dir("synthetic");
    let marked = synthetic_chart().synthetic().synthetic();
    assert_eq!(marked.title, format!("{SYNTHETIC_TITLE}Figure 4: Austria"));
    let files = write(&marked, &dir.join("fig4"), &[Format::Svg]).unwrap();
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(svg.contains("SYNTHETIC DATA — Figure 4: Austria"), "{svg}");
    let files = write(&synthetic_chart(), &dir.join("real"), &[Format::Svg]).unwrap();
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(!svg.contains("SYNTHETIC"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_chart_without_panels_is_an_error() {
    let chart = Chart {
        title: "empty".into(),
        panels: vec![],
    };
    let dir = temp_dir("none");
    assert!(matches!(
        write(&chart, &dir.join("x"), &[Format::Svg]),
        Err(PlotError::NoPanel)
    ));
    assert!(!dir.exists());
}

#[test]
fn figure7_marks_each_peak_and_skips_methods_without_curves() {
    let solid = LineStyle {
        color: 2,
        dash: Dash::Solid,
    };
    let dotted = LineStyle {
        color: 0,
        dash: Dash::Dotted,
    };
    let methods = vec![
        (
            "proposed method".to_string(),
            solid,
            // Out of order, with a tie at the peak: the first reach (40k) counts.
            vec![point(80_000, 1.3), point(0, 0.1), point(40_000, 1.3)],
        ),
        ("follow_the_gap".to_string(), dotted, vec![]),
        (
            "sac".to_string(),
            dotted,
            vec![point(0, 0.2), point(60_000, 0.9)],
        ),
    ];
    let panel = figure7_panel("Austria", &methods);
    let labels: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["proposed method", "sac"]);
    assert_eq!(panel.vlines.len(), 2);
    assert_eq!(panel.vlines[0].x, 40_000.0);
    assert_eq!(panel.vlines[0].text, "1.30");
    assert_eq!(panel.vlines[1].x, 60_000.0);
    assert_eq!(panel.vlines[1].style, dotted);
    // Points are drawn in step order.
    assert_eq!(
        panel.series[0].points,
        [
            (0.0, 0.1f32 as f64),
            (40_000.0, 1.3f32 as f64),
            (80_000.0, 1.3f32 as f64)
        ]
    );
    let dir = temp_dir("fig7");
    let chart = Chart {
        title: "Figure 7".into(),
        panels: vec![panel],
    };
    let files = write(&chart, &dir.join("figure7"), &[Format::Svg]).unwrap();
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(svg.contains("1.30") && svg.contains("0.90"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn step_labels_use_k_and_m() {
    assert_eq!(steps_label(0.0), "0");
    assert_eq!(steps_label(40_000.0), "40k");
    assert_eq!(steps_label(1_250_000.0), "1.25M");
    assert_eq!(steps_label(2_000_000.0), "2M");
    assert_eq!(steps_label(512.0), "512");
}

#[test]
fn a_band_is_drawn_under_its_line_and_widens_the_axes() {
    let dir = temp_dir("band");
    let mut chart = synthetic_chart();
    let plain = write(&chart, &dir.join("plain"), &[Format::Svg]).unwrap();
    let plain = std::fs::read_to_string(&plain[0]).unwrap();
    assert!(!plain.contains("<polygon"), "no band, no polygon");
    // A band from -1 to 9 around a line that stays within 0..3.
    chart.panels[1].bands.push(Band {
        points: (0..50)
            .map(|k| (k as f64 * 20_000.0, -1.0, 9.0))
            .chain(std::iter::once((f64::NAN, 0.0, 0.0)))
            .collect(),
        color: 2,
    });
    assert_eq!(render::bounds_for_test(&chart.panels[1]).1 .0, -1.5);
    let files = write(&chart, &dir.join("band"), &[Format::Svg, Format::Png]).unwrap();
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    let polygon = svg.find("<polygon").expect("the band is drawn");
    // Green (palette 2) and translucent, before the lines (drawn as polylines).
    assert!(svg[polygon..].starts_with("<polygon") && svg[polygon..].contains("#2CA02C"));
    assert!(polygon < svg.rfind("<polyline").unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}
