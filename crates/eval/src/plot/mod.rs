//! Line plots of training runs, styled like the paper's Figures 4–7.
//!
//! A [`Chart`] is a row of [`Panel`]s (for the ablation figures: reward loss beside evaluation
//! progress, one chart per track) drawn by [`write`] as SVG and PNG. Both backends are pure Rust:
//! SVG leaves text to the viewer, PNG draws it with DejaVu Sans embedded in the binary, so no
//! fontconfig or freetype is needed.
//!
//! Styles follow the paper's conventions: a [`LineStyle`] is a colour from [`PALETTE`]
//! (matplotlib's default cycle, which the paper's figures use) and a [`Dash`]. Figure 5 tells GRU
//! (dashed) from LS3C (solid); Figure 6 tells inputs apart by dash and divergences by colour;
//! Figure 7 draws learning baselines dotted, base Dreamers dashed, the proposed method solid, with a
//! vertical line at each run's peak ([`figure7_panel`]).
//!
//! ```no_run
//! use eval::plot::{write, Chart, Dash, Format, LineStyle, Panel, Series};
//!
//! let panel = Panel {
//!     title: "Austria".into(),
//!     x_label: "env steps".into(),
//!     y_label: "progress".into(),
//!     series: vec![Series {
//!         label: "polarbarchart".into(),
//!         points: vec![(0.0, 0.1), (50_000.0, 0.6), (100_000.0, 1.1)],
//!         style: LineStyle { color: 2, dash: Dash::Solid },
//!     }],
//!     vlines: vec![],
//!     bands: vec![],
//! };
//! let chart = Chart { title: "Figure 4".into(), panels: vec![panel] };
//! let files = write(&chart, "figure4-austria".as_ref(), &[Format::Svg, Format::Png])?;
//! # Ok::<(), eval::plot::PlotError>(())
//! ```

mod render;

use std::path::{Path, PathBuf};

use crate::peak::{peak, CurvePoint};

/// Matplotlib's default colour cycle (`tab10`), as RGB: blue, orange, green, red, purple, brown,
/// pink, grey, olive, cyan. The paper's figures use its first three for their three families.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (0x1f, 0x77, 0xb4),
    (0xff, 0x7f, 0x0e),
    (0x2c, 0xa0, 0x2c),
    (0xd6, 0x27, 0x28),
    (0x94, 0x67, 0xbd),
    (0x8c, 0x56, 0x4b),
    (0xe3, 0x77, 0xc2),
    (0x7f, 0x7f, 0x7f),
    (0xbc, 0xbd, 0x22),
    (0x17, 0xbe, 0xcf),
];

/// How a line is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// A continuous line.
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dots.
    Dotted,
}

/// A line's colour and dash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineStyle {
    /// Index into [`PALETTE`], taken modulo its length.
    pub color: usize,
    /// The stroke pattern.
    pub dash: Dash,
}

/// One labelled line.
#[derive(Clone, Debug)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// `(x, y)` points, drawn in the given order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Colour and dash.
    pub style: LineStyle,
}

/// A vertical marker line across a panel, with its text at the top (Figure 7's peaks).
#[derive(Clone, Debug)]
pub struct VLine {
    /// Where, in x units.
    pub x: f64,
    /// The text written at the top of the line (e.g. the peak progress).
    pub text: String,
    /// Colour and dash.
    pub style: LineStyle,
}

/// A shaded range around a line: the spread of the runs behind a seed-mean curve, drawn under
/// the lines in the line's colour, translucent.
#[derive(Clone, Debug)]
pub struct Band {
    /// `(x, low, high)` points in x order; non-finite points are skipped.
    pub points: Vec<(f64, f64, f64)>,
    /// Index into [`PALETTE`], as the line's [`LineStyle::color`].
    pub color: usize,
}

/// One set of axes.
#[derive(Clone, Debug)]
pub struct Panel {
    /// The caption above the axes.
    pub title: String,
    /// The x axis description.
    pub x_label: String,
    /// The y axis description.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Vertical markers.
    pub vlines: Vec<VLine>,
    /// Shaded ranges, drawn before the lines.
    pub bands: Vec<Band>,
}

/// A row of panels under one title.
#[derive(Clone, Debug)]
pub struct Chart {
    /// The title above all panels.
    pub title: String,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
}

/// What [`Chart::synthetic`] puts before the title of a chart of made-up data.
pub const SYNTHETIC_TITLE: &str = "SYNTHETIC DATA — ";

impl Chart {
    /// The same chart marked as drawn from made-up data: its title starts with
    /// [`SYNTHETIC_TITLE`], so the image itself says so wherever it is shown.
    pub fn synthetic(mut self) -> Self {
        if !self.title.starts_with(SYNTHETIC_TITLE) {
            self.title.insert_str(0, SYNTHETIC_TITLE);
        }
        self
    }
}

/// An output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics (`.svg`); text is left to the viewer's fonts.
    Svg,
    /// A bitmap (`.png`), text drawn with the embedded DejaVu Sans.
    Png,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }
}

/// What can go wrong while plotting.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output directory could not be created.
    #[error("{path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The plotting backend failed (drawing or writing the file).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The output file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
    /// The chart has no panel.
    #[error("a chart needs at least one panel")]
    NoPanel,
}

/// Pixel size of one panel; a chart is as wide as its panels side by side.
pub const PANEL_SIZE: (u32, u32) = (640, 420);

/// Draws `chart` to `stem.<ext>` for each format, creating the parent directory; returns the
/// files written, in the order of `formats`.
pub fn write(chart: &Chart, stem: &Path, formats: &[Format]) -> Result<Vec<PathBuf>, PlotError> {
    if chart.panels.is_empty() {
        return Err(PlotError::NoPanel);
    }
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let mut files = Vec::new();
    for &format in formats {
        // `with_extension` would cut a stem like `run.v2` at its dot.
        let mut name = stem.as_os_str().to_owned();
        name.push(".");
        name.push(format.extension());
        let path = PathBuf::from(name);
        render::draw(chart, &path, format).map_err(|message| PlotError::Draw {
            path: path.clone(),
            message,
        })?;
        files.push(path);
    }
    Ok(files)
}

/// An evaluation curve as plot points `(step, progress)`, sorted by step (a run's `eval.jsonl` is
/// in step order already; a resumed run may repeat a step, which sorting keeps adjacent).
pub fn curve_points(curve: &[CurvePoint]) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = curve
        .iter()
        .map(|p| (p.step as f64, f64::from(p.progress)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

/// The Figure 7 panel of one track: one progress curve per method, and a vertical line at each
/// curve's peak ([`crate::peak`]: first step of the best progress) labelled with the progress
/// there, as the paper does. Methods without points (not run, or drivers that do not learn) are
/// left out; `methods` gives label, style and curve, steps in the paper's unit, simulator steps of
/// 0.01 s.
pub fn figure7_panel(track: &str, methods: &[(String, LineStyle, Vec<CurvePoint>)]) -> Panel {
    let mut series = Vec::new();
    let mut vlines = Vec::new();
    for (label, style, curve) in methods {
        let Some(p) = peak(curve) else { continue };
        series.push(Series {
            label: label.clone(),
            points: curve_points(curve),
            style: *style,
        });
        vlines.push(VLine {
            x: p.step as f64,
            text: format!("{:.2}", p.progress),
            style: *style,
        });
    }
    Panel {
        title: track.to_string(),
        x_label: "simulator steps (0.01 s)".to_string(),
        y_label: "progress (laps)".to_string(),
        series,
        vlines,
        bands: Vec::new(),
    }
}

/// `1_250_000` → `1.25M`, `40_000` → `40k`: axis labels for environment steps.
pub fn steps_label(x: f64) -> String {
    let a = x.abs();
    let (v, unit) = if a >= 1e6 {
        (x / 1e6, "M")
    } else if a >= 1e3 {
        (x / 1e3, "k")
    } else {
        (x, "")
    };
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s}{unit}")
}

#[cfg(test)]
mod test;
