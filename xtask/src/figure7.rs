//! The paper's Figure 7 for `cargo xtask table5`: progress against env steps per method and
//! track, with a vertical line at each curve's peak.
//!
//! Only methods with an evaluation curve are drawn: the rows of Table 5 that are points of the
//! ablation grid, read from `cargo xtask ablate`'s run directories (seed 0) or else from the
//! committed training records ([`crate::records`]) — dreamerv1+lidar (lidar, GRU, KL),
//! dreamerv1+lidaroccupancy (lidaroccupancy, GRU, KL) and the proposed method (polarbarchart,
//! LS3C, DCD) — and DreamerV2 (+lidar, +lidaroccupancy) and the model-free baselines (PPO, SAC,
//! D4PG, MPO) from their records. The classical drivers do not learn (one evaluation at step 0),
//! so they have no curve. Where no method has one, no plot is written.

use std::path::{Path, PathBuf};

use anyhow::Context;
use eval::plot::{self, Chart, Dash, Format, LineStyle};
use eval::{CurvePoint, RunDir};

use crate::records::{sim_steps_per_agent_step, to_sim_steps};

/// Table 5 rows that are ablation-grid points: `(method, run-directory prefix)`; the run
/// directory is `<prefix>-<track>-s0`.
pub const FROM_ABLATE: [(&str, &str); 3] = [
    ("dreamerv1+lidar", "lidar-gru-kl"),
    ("dreamerv1+lidaroccupancy", "lidaroccupancy-gru-kl"),
    ("proposed method", "polarbarchart-ls3c-dcd"),
];

/// The paper's line styles: learning baselines (model-free, model-based) dotted, base Dreamers
/// dashed, the proposed method solid; one colour per method.
pub fn style(method_idx: usize, family: &str) -> LineStyle {
    let dash = match family {
        "proposed" => Dash::Solid,
        "dreamer" => Dash::Dashed,
        _ => Dash::Dotted,
    };
    LineStyle {
        color: method_idx,
        dash,
    }
}

/// One method's curve per track (empty where it has none).
pub struct MethodCurves {
    /// The method's name, as in Table 5.
    pub method: String,
    /// Its line style.
    pub style: LineStyle,
    /// Per track of the table's columns, its evaluation curve.
    pub curves: Vec<Vec<CurvePoint>>,
    /// Per track, the run directory the curve was read from (`None` where there is no curve).
    pub dirs: Vec<Option<PathBuf>>,
    /// Whether a curve comes from a run of made-up records (its `SYNTHETIC` marker).
    pub synthetic: bool,
}

/// The curves of the [`FROM_ABLATE`] methods on `tracks` (names) found under `ablate_dir`, in
/// simulator steps of 0.01 s.
pub fn from_ablate(
    ablate_dir: Option<&Path>,
    tracks: &[String],
) -> anyhow::Result<Vec<MethodCurves>> {
    let mut methods = Vec::new();
    for (i, (method, prefix)) in FROM_ABLATE.iter().enumerate() {
        let mut curves = vec![Vec::new(); tracks.len()];
        let mut dirs = vec![None; tracks.len()];
        let mut synthetic = false;
        for (t, track) in tracks.iter().enumerate() {
            let Some(dir) = ablate_dir
                .map(|d| d.join(format!("{prefix}-{track}-s0")))
                .filter(|d| d.join("config.toml").exists())
            else {
                continue;
            };
            let reading = || format!("reading {}", dir.display());
            let rd = RunDir::open(&dir).with_context(reading)?;
            // A config that is not TOML (a hand-made test run) takes the defaults.
            let config = rd
                .config()
                .with_context(reading)?
                .parse()
                .unwrap_or_default();
            let per_agent = sim_steps_per_agent_step(&config);
            curves[t] = to_sim_steps(rd.eval_curve().with_context(reading)?, per_agent);
            dirs[t] = Some(dir.clone());
            synthetic |= rd.synthetic()?.is_some();
        }
        let family = if *method == "proposed method" {
            "proposed"
        } else {
            "dreamer"
        };
        methods.push(MethodCurves {
            method: method.to_string(),
            style: style(i, family),
            curves,
            dirs,
            synthetic,
        });
    }
    Ok(methods)
}

/// Writes `<out_dir>/figure7.svg` and `.png` (one panel per track of `tracks`) when any method
/// has a curve; returns the files, or none.
pub fn write(
    out_dir: &Path,
    methods: &[MethodCurves],
    tracks: &[String],
) -> anyhow::Result<Vec<PathBuf>> {
    if methods.iter().all(|m| m.curves.iter().all(Vec::is_empty)) {
        return Ok(Vec::new());
    }
    let panels = tracks
        .iter()
        .enumerate()
        .map(|(t, name)| {
            let mut title = name.clone();
            if let Some(first) = title.get_mut(..1) {
                first.make_ascii_uppercase();
            }
            let per_track: Vec<_> = methods
                .iter()
                .map(|m| (m.method.clone(), m.style, m.curves[t].clone()))
                .collect();
            plot::figure7_panel(&title, &per_track)
        })
        .collect();
    let chart = Chart {
        title: "Figure 7: progress of the learning methods (vertical lines: peaks)".to_string(),
        panels,
    };
    let chart = if methods.iter().any(|m| m.synthetic) {
        chart.synthetic()
    } else {
        chart
    };
    Ok(plot::write(
        &chart,
        &out_dir.join("figure7"),
        &[Format::Svg, Format::Png],
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_tracks() -> Vec<String> {
        ["austria", "columbia", "treitlstrasse"]
            .map(String::from)
            .to_vec()
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-fig7-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn nothing_is_plotted_without_curves() {
        let dir = temp_dir("empty");
        let methods = from_ablate(Some(&dir), &paper_tracks()).unwrap();
        assert_eq!(methods.len(), 3);
        assert!(write(&dir, &methods, &paper_tracks()).unwrap().is_empty());
        assert!(!dir.join("figure7.svg").exists());
    }

    #[test]
    fn synthetic_curves_from_ablate_runs_are_plotted_with_peaks() {
        let dir = temp_dir("synthetic");
        // The proposed method on Columbia only; the others have no runs.
        let rd = RunDir::create(dir.join("polarbarchart-ls3c-dcd-columbia-s0"), "x = 1\n").unwrap();
        for (step, progress) in [(0, 0.1), (10_000, 1.56), (20_000, 1.2)] {
            let line = format!("{{\"step\":{step},\"progress\":{progress},\"episodes\":[]}}\n");
            let path = rd.eval_path();
            let mut text = std::fs::read_to_string(&path).unwrap_or_default();
            text += &line;
            std::fs::write(&path, text).unwrap();
        }
        let before = from_ablate(Some(&dir), &paper_tracks()).unwrap();
        assert!(before.iter().all(|m| !m.synthetic));
        rd.mark_synthetic("xtask's figure7 test").unwrap();
        let methods = from_ablate(Some(&dir), &paper_tracks()).unwrap();
        assert!(methods[2].synthetic && !methods[0].synthetic);
        assert_eq!(methods[2].curves[1].len(), 3);
        assert!(methods[0].curves.iter().all(Vec::is_empty));
        assert_eq!(methods[2].style.dash, Dash::Solid);
        assert_eq!(methods[0].style.dash, Dash::Dashed);
        let files = write(&dir, &methods, &paper_tracks()).unwrap();
        assert_eq!(files.len(), 2);
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(svg.contains("proposed method") && svg.contains("1.56"));
        assert!(svg.contains("SYNTHETIC DATA — Figure 7"));
        assert!(
            !svg.contains("dreamerv1+lidar<"),
            "a method without a curve has a legend entry"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
