//! Drawing a [`Chart`] with plotters, on either backend.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::{steps_label, Band, Chart, Dash, Format, LineStyle, Panel, PALETTE, PANEL_SIZE};

/// The font family every text is drawn with: the embedded DejaVu Sans is registered under it.
const FONT: &str = "sans-serif";

/// Registers the embedded font with plotters' `ab_glyph` text renderer, once per process.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped by the `dejavu` crate; a failure here is a
        // broken build, and PNG text would then be missing, so say it loudly.
        for (style, bytes) in [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
        ] {
            if plotters::style::register_font(FONT, style, bytes).is_err() {
                eprintln!("eval::plot: the embedded DejaVu Sans font did not load");
            }
        }
    });
}

/// Draws `chart` into `path` in `format`; errors are the backend's messages.
pub(super) fn draw(chart: &Chart, path: &Path, format: Format) -> Result<(), String> {
    let n = chart.panels.len() as u32;
    let size = (PANEL_SIZE.0 * n, PANEL_SIZE.1 + 40);
    // Both backends need the font: PNG to draw text, SVG to measure it for the layout.
    register_font();
    match format {
        Format::Svg => draw_on(SVGBackend::new(path, size).into_drawing_area(), chart),
        Format::Png => draw_on(BitMapBackend::new(path, size).into_drawing_area(), chart),
    }
}

fn draw_on<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&chart.title, (FONT, 22).into_font().style(FontStyle::Bold))
        .map_err(err)?;
    let areas = body.split_evenly((1, chart.panels.len()));
    for (area, panel) in areas.iter().zip(&chart.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(err)
}

fn color(style: LineStyle) -> RGBColor {
    let (r, g, b) = PALETTE[style.color % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Dash and gap lengths in pixels of a [`Dash`]; `None` for a solid line.
fn pattern(dash: Dash) -> Option<(u32, u32)> {
    match dash {
        Dash::Solid => None,
        Dash::Dashed => Some((9, 5)),
        Dash::Dotted => Some((2, 4)),
    }
}

/// A band's finite points.
fn band_points(band: &Band) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    band.points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
}

/// The axis ranges: all finite points, band edges and marker lines, y padded by 5 % (and a unit
/// range where everything sits on one value, so the axes never collapse).
fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let edges = panel
        .bands
        .iter()
        .flat_map(|b| band_points(b).flat_map(|(x, lo, hi)| [(x, lo), (x, hi)]));
    let pts: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().filter(finite).copied())
        .chain(edges)
        .collect();
    let xs = pts
        .iter()
        .map(|p| p.0)
        .chain(panel.vlines.iter().map(|v| v.x));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (mut y0, mut y1) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    } else if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (0.0, 1.0);
    } else if y1 <= y0 {
        (y0, y1) = (y0 - 0.5, y1 + 0.5);
    }
    let pad = 0.05 * (y1 - y0);
    // Headroom above for Figure 7's peak labels.
    let top = if panel.vlines.is_empty() {
        pad
    } else {
        3.0 * pad
    };
    ((x0, x1), (y0 - pad, y1 + top))
}

/// [`bounds`], for the tests.
#[cfg(test)]
pub(super) fn bounds_for_test(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    bounds(panel)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let ((x0, x1), (y0, y1)) = bounds(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 17))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|x| steps_label(*x))
        .y_label_formatter(&|y| format!("{y:.2}"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;

    // Bands first, so that every line stays visible on top of them.
    for band in &panel.bands {
        let upper = band_points(band).map(|(x, _, hi)| (x, hi));
        let lower: Vec<(f64, f64)> = band_points(band).map(|(x, lo, _)| (x, lo)).collect();
        let outline: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
        if outline.len() >= 3 {
            let fill = color(LineStyle {
                color: band.color,
                dash: Dash::Solid,
            })
            .mix(0.18)
            .filled();
            chart
                .draw_series(std::iter::once(Polygon::new(outline, fill)))
                .map_err(err)?;
        }
    }

    for s in &panel.series {
        let points: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .copied()
            .collect();
        let stroke = ShapeStyle::from(color(s.style)).stroke_width(2);
        let anno = match pattern(s.style.dash) {
            None => chart
                .draw_series(LineSeries::new(points, stroke))
                .map_err(err)?,
            Some((dash, gap)) => chart
                .draw_series(DashedLineSeries::new(points, dash, gap, stroke))
                .map_err(err)?,
        };
        let dash = s.style.dash;
        anno.label(s.label.as_str())
            .legend(move |(x, y)| match pattern(dash) {
                None => PathElement::new(vec![(x, y), (x + 24, y)], stroke).into_dyn(),
                Some((d, g)) => {
                    DashedPathElement::new(vec![(x, y), (x + 24, y)], d, g, stroke).into_dyn()
                }
            });
    }

    for v in &panel.vlines {
        let stroke = ShapeStyle::from(color(v.style).mix(0.7)).stroke_width(1);
        let line = vec![(v.x, y0), (v.x, y1)];
        match pattern(v.style.dash) {
            None => chart.draw_series(LineSeries::new(line, stroke)),
            Some((d, g)) => chart.draw_series(DashedLineSeries::new(line, d, g, stroke)),
        }
        .map_err(err)?;
        let at = (v.x, y1 - 0.02 * (y1 - y0));
        let text = Text::new(
            v.text.clone(),
            at,
            (FONT, 12).into_font().color(&color(v.style)),
        );
        chart.draw_series(std::iter::once(text)).map_err(err)?;
    }

    if panel.series.is_empty() {
        let at = (x0 + 0.4 * (x1 - x0), y0 + 0.5 * (y1 - y0));
        let text = Text::new(
            "no data",
            at,
            (FONT, 16).into_font().color(&RGBColor(120, 120, 120)),
        );
        chart.draw_series(std::iter::once(text)).map_err(err)?;
    } else {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}
