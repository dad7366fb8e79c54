//! Writing `report.md` from the sweep's run directories: the paper's Figures 4-6 as tables and
//! plots per track, their statistics over seeds, an aggregate over tracks, and the paper's claims
//! checked against the intervals ([`super::claims`]).

use std::path::{Path, PathBuf};

use eval::plot::{self, Band, Chart, Dash, Format, LineStyle, Panel, Series};
use eval::stats::{stratified_iqm_ci, RESAMPLES};
use eval::{CurvePoint, PeakAggregate, Stats};

use super::exec::State;
use super::grid::{Figure, Run, CELLS, DIVERGENCES, FIGURES, INPUTS};
use super::metrics::{
    cell, finished, first_lap_cell, percent_cell, RunMetrics, VariantStats, FINAL_ROUNDS, LAP,
    RACING_DREAMER_SIM_PER_AGENT,
};
use super::summary::{Summary, SPIKE_FACTOR, SPIKE_WINDOW};

/// A figure's variant (one line of its plots, one row of its tables): its label and style.
fn variant(figure: &Figure, run: &Run) -> (String, LineStyle) {
    let input = INPUTS.iter().position(|&i| i == run.input).unwrap_or(0);
    match figure.number {
        // Colour per input.
        4 => (
            run.input.to_string(),
            LineStyle {
                color: input,
                dash: Dash::Solid,
            },
        ),
        // Colour per input; the paper draws GRU dashed, LS3C solid.
        5 => {
            let dash = if run.cell == "gru" {
                Dash::Dashed
            } else {
                Dash::Solid
            };
            (
                format!("{}+{}", run.input, run.cell),
                LineStyle { color: input, dash },
            )
        }
        // The paper: lidar dotted, lidaroccupancy dashed, polarbarchart solid; Hellinger blue,
        // KL orange, DCD green.
        _ => {
            let dash = [Dash::Dotted, Dash::Dashed, Dash::Solid][input];
            let color = match run.divergence {
                "hellinger" => 0,
                "kl" => 1,
                _ => 2,
            };
            (
                format!("{}+{}", run.input, run.divergence),
                LineStyle { color, dash },
            )
        }
    }
}

/// Seed-mean curve: the i-th point is the mean over the seeds of their i-th points (runs of one
/// configuration log and evaluate on the same schedule), cut to the shortest seed.
fn mean_curve(curves: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let n = curves.iter().map(Vec::len).min().unwrap_or(0);
    let k = curves.len() as f64;
    (0..n)
        .map(|i| {
            let (x, y) = curves
                .iter()
                .fold((0.0, 0.0), |(x, y), c| (x + c[i].0, y + c[i].1));
            (x / k, y / k)
        })
        .collect()
}

/// The seeds' range around [`mean_curve`]: `(mean x, min y, max y)` of the i-th points, cut to
/// the shortest seed; empty below two seeds (one seed has no spread to show).
fn range_band(curves: &[Vec<(f64, f64)>]) -> Vec<(f64, f64, f64)> {
    if curves.len() < 2 {
        return Vec::new();
    }
    let n = curves.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let x = curves.iter().map(|c| c[i].0).sum::<f64>() / curves.len() as f64;
            let ys = curves.iter().map(|c| c[i].1);
            let lo = ys.clone().fold(f64::INFINITY, f64::min);
            (x, lo, ys.fold(f64::NEG_INFINITY, f64::max))
        })
        .collect()
}

fn fmt_stats(s: Option<Stats>, digits: usize) -> String {
    match s {
        None => "–".to_string(),
        Some(s) if s.min == s.max => format!("{:.digits$}", s.mean),
        Some(s) => format!(
            "{:.digits$} ({:.digits$}–{:.digits$})",
            s.mean, s.min, s.max
        ),
    }
}

/// What the report's tables hold and how their numbers are made.
fn method_text() -> String {
    format!(
        "\nPer figure and track, two tables. **Runs**: every selected run, finished or not: final \
         progress (last evaluation), progress at peak and step at peak (`eval::peak`: the first \
         step of the best evaluation), mean over seeds with the range in brackets, and \
         reward-loss spikes summed over seeds (a spike is a burst of training rounds whose reward \
         loss exceeds {SPIKE_FACTOR} x the median of the {SPIKE_WINDOW} rounds before it). \
         **Over seeds**: the finished runs only (a `done` marker, so every seed trained for the \
         budget), each cell the mean over seeds with its 95 % percentile-bootstrap interval in \
         brackets ({RESAMPLES} resamples of the seeds, fixed generator seed) and the number of \
         seeds `n`; with one seed there is no interval and the cell shows the value and `n=1`. \
         Final reward loss: the mean of a run's last {FINAL_ROUNDS} training rounds. AUC \
         progress: a run's mean progress over its evaluations (the area under its progress curve \
         per evaluation). First lap: agent steps to the first evaluation with progress >= {LAP}; \
         runs that never got there are counted (`k/n reached`) and the steps are over those that \
         did. Crashing episodes: the share of a run's evaluation episodes that ended in a \
         collision. Seconds per update: the run's gradient-update time over its updates. Plots: \
         the seed mean, shaded from the seeds' minimum to their maximum.\n\
         \nPer figure, across tracks: the interquartile mean (IQM) of the runs of all tracks \
         pooled, with its stratified-bootstrap 95 % interval (seeds resampled within each track), \
         as rliable (Agarwal et al. 2021) recommends for few runs over several tasks.\n\
         \nSteps: an agent step of these runs is {} simulator steps of 0.01 s (their \
         `env.action_repeat`); racing_dreamer's agent step is {RACING_DREAMER_SIM_PER_AGENT} of \
         them, so its step counts are the simulator steps here divided by \
         {RACING_DREAMER_SIM_PER_AGENT}. Steps are given both ways.\n",
        // The default is an f32 product: 3 x 0.01 s / 0.01 s prints as 2.9999999.
        (crate::records::sim_steps_per_agent_step(&toml::Table::new()) * 100.0).round() / 100.0
    )
}

/// Writes `<out>/report.md` and the figures' plots under `<out>/plots/`; returns the report path.
/// `summaries` are the runs of the sweep (a filtered sweep reports only its slice).
pub fn write(out: &Path, summaries: &[Summary], notes: &str) -> anyhow::Result<PathBuf> {
    let synthetic: Vec<&Summary> = summaries.iter().filter(|s| s.synthetic.is_some()).collect();
    let mut md = String::from("# Ablations: the paper's Figures 4–6");
    if !synthetic.is_empty() {
        md += " (SYNTHETIC DATA)";
    }
    md += "\n\n";
    md += notes;
    md += &method_text();
    let done = summaries.iter().filter(|s| s.state == State::Done).count();
    md += &format!("\nRuns: {} selected, {done} done.\n", summaries.len());
    md += &format!("\n{}\n", eval::Provenance::capture());
    if !synthetic.is_empty() {
        md += &format!(
            "\n**SYNTHETIC DATA:** {} of these runs hold made-up records, not training results \
             (their `SYNTHETIC` marker says what made them); every table and plot they enter is \
             marked so.\n",
            synthetic.len()
        );
        for s in synthetic {
            md += &format!(
                "\n- {}: {}",
                s.run.name(),
                s.synthetic.as_deref().unwrap_or("")
            );
        }
        md += "\n";
    }
    for s in summaries.iter().filter(|s| s.error.is_some()) {
        md += &format!(
            "\n- {}: unreadable: {}",
            s.run.name(),
            s.error.as_deref().unwrap_or("")
        );
    }
    for figure in &FIGURES {
        let members: Vec<&Summary> = summaries
            .iter()
            .filter(|s| (figure.contains)(&s.run))
            .collect();
        if members.is_empty() {
            continue;
        }
        md += &format!("\n## Figure {}: {}\n", figure.number, figure.title);
        for track in tracks_of(&members) {
            let on_track: Vec<&Summary> = members
                .iter()
                .copied()
                .filter(|s| s.run.track == track)
                .collect();
            md += &figure_track(out, figure, track, &on_track)?;
        }
        md += &across_tracks(figure, &members);
    }
    md += &headline(summaries);
    md += &super::claims::section(summaries);
    std::fs::create_dir_all(out)?;
    let path = out.join("report.md");
    std::fs::write(&path, md)?;
    Ok(path)
}

/// The tracks of `runs` in grid order (the paper's three unless `--tracks` named others).
fn tracks_of<'a>(runs: &[&'a Summary]) -> Vec<&'a str> {
    let mut tracks: Vec<&str> = Vec::new();
    for s in runs {
        if !tracks.contains(&s.run.track.as_str()) {
            tracks.push(&s.run.track);
        }
    }
    tracks
}

/// A figure's variants among `runs`, in grid order (input, then cell or divergence), with the
/// runs of each.
fn variants<'a>(
    figure: &Figure,
    runs: &[&'a Summary],
) -> Vec<(String, LineStyle, Vec<&'a Summary>)> {
    let mut out: Vec<(String, LineStyle, Vec<&Summary>)> = Vec::new();
    for input in INPUTS {
        for cell in CELLS {
            for divergence in DIVERGENCES {
                for s in runs.iter().copied().filter(|s| {
                    s.run.input == input && s.run.cell == cell && s.run.divergence == divergence
                }) {
                    let (label, style) = variant(figure, &s.run);
                    match out.iter_mut().find(|v| v.0 == label) {
                        Some(v) => v.2.push(s),
                        None => out.push((label, style, vec![s])),
                    }
                }
            }
        }
    }
    out
}

/// The introduction and header of a table over seeds.
const OVER_SEEDS_HEADER: &str = "\nOver seeds (finished runs; mean [95 % bootstrap interval] (n)):\n\n\
     | variant | final reward loss | spikes per run | AUC progress | peak progress | first lap | crashing episodes | s per update |\n\
     |---|---:|---:|---:|---:|---:|---:|---:|\n";

/// A variant's row of a table over seeds ([`VariantStats`] of its finished `seeds`).
fn over_seeds_row(label: &str, seeds: &[&Summary]) -> String {
    let v = VariantStats::of(seeds);
    format!(
        "| {label} | {} | {} | {} | {} | {} | {} | {} |\n",
        cell(v.final_reward_loss.as_ref(), 3),
        cell(v.spikes.as_ref(), 1),
        cell(v.auc_progress.as_ref(), 3),
        cell(v.peak_progress.as_ref(), 3),
        first_lap_cell(&v.first_lap),
        percent_cell(v.crash_fraction.as_ref()),
        cell(v.update_s.as_ref(), 3),
    )
}

/// The full configurations of claim (iv), which no figure holds together (the proposed one is in
/// none): `(label, input, cell, divergence)`.
pub(crate) const HEADLINE: [(&str, &str, &str, &str); 2] = [
    (
        "polarbarchart-ls3c-dcd (proposed)",
        "polarbarchart",
        "ls3c",
        "dcd",
    ),
    ("lidar-gru-kl (DreamerV1 + lidar)", "lidar", "gru", "kl"),
];

/// The proposed configuration beside DreamerV1 + lidar, per track, over seeds.
fn headline(summaries: &[Summary]) -> String {
    let members: Vec<&Summary> = summaries
        .iter()
        .filter(|s| {
            HEADLINE
                .iter()
                .any(|h| (s.run.input, s.run.cell, s.run.divergence) == (h.1, h.2, h.3))
        })
        .collect();
    if members.is_empty() {
        return String::new();
    }
    let mut md = String::from("\n## The proposed configuration and DreamerV1 + lidar\n");
    for track in tracks_of(&members) {
        let marker = if members
            .iter()
            .any(|s| s.run.track == track && s.synthetic.is_some())
        {
            " (SYNTHETIC DATA)"
        } else {
            ""
        };
        md += &format!("\n### {track}{marker}\n");
        let mut done = Vec::new();
        let mut rows = String::new();
        for (label, input, cell, divergence) in HEADLINE {
            let seeds: Vec<&Summary> = members
                .iter()
                .copied()
                .filter(|s| s.run.track == track)
                .filter(|s| {
                    (s.run.input, s.run.cell, s.run.divergence) == (input, cell, divergence)
                })
                .collect();
            let n_done = seeds.iter().filter(|s| s.state == State::Done).count();
            done.push(format!("{label} {n_done}/{}", seeds.len()));
            rows += &over_seeds_row(label, &seeds);
        }
        md += &format!("\nSeeds done: {}.\n", done.join(", "));
        md += OVER_SEEDS_HEADER;
        md += &rows;
    }
    md
}

/// One figure's tables and plot for one track.
fn figure_track(
    out: &Path,
    figure: &Figure,
    track: &str,
    runs: &[&Summary],
) -> anyhow::Result<String> {
    let variants = variants(figure, runs);
    let synthetic = runs.iter().any(|s| s.synthetic.is_some());
    let marker = if synthetic { " (SYNTHETIC DATA)" } else { "" };
    let mut md = format!(
        "\n### {track}{marker}\n\nRuns:\n\n| variant | seeds done | final progress | progress at peak | step at peak (sim steps) | step at peak | reward-loss spikes |\n|---|---:|---:|---:|---:|---:|---:|\n"
    );
    let mut stats_md = String::from(OVER_SEEDS_HEADER);
    let (mut loss_series, mut progress_series) = (Vec::new(), Vec::new());
    let (mut loss_bands, mut progress_bands) = (Vec::new(), Vec::new());
    for (label, style, seeds) in &variants {
        let curves: Vec<&[CurvePoint]> = seeds.iter().map(|s| s.curve.as_slice()).collect();
        let agg = PeakAggregate::of_curves(&curves);
        let finals = Stats::of(seeds.iter().filter_map(|s| s.final_progress()));
        let spikes: usize = seeds.iter().map(|s| s.spikes()).sum();
        let n_done = seeds.iter().filter(|s| s.state == State::Done).count();
        let sim_per_agent = seeds.first().map_or(3.0, |s| s.sim_per_agent);
        let sim_step = agg.as_ref().map(|a| Stats {
            mean: a.step.mean * sim_per_agent,
            min: a.step.min * sim_per_agent,
            max: a.step.max * sim_per_agent,
        });
        md += &format!(
            "| {label} | {n_done}/{} | {} | {} | {} | {} | {spikes} |\n",
            seeds.len(),
            fmt_stats(finals, 3),
            fmt_stats(agg.as_ref().map(|a| a.progress), 3),
            fmt_stats(sim_step, 0),
            fmt_stats(agg.as_ref().map(|a| a.step), 0),
        );
        stats_md += &over_seeds_row(label, seeds);
        let progress: Vec<Vec<(f64, f64)>> = seeds
            .iter()
            .filter(|s| !s.curve.is_empty())
            .map(|s| plot::curve_points(&s.curve))
            .collect();
        let loss: Vec<Vec<(f64, f64)>> = seeds
            .iter()
            .filter(|s| !s.reward_loss.is_empty())
            .map(|s| s.reward_loss.iter().map(|&(x, y)| (x as f64, y)).collect())
            .collect();
        for (curves, series, bands) in [
            (&progress, &mut progress_series, &mut progress_bands),
            (&loss, &mut loss_series, &mut loss_bands),
        ] {
            if curves.is_empty() {
                continue;
            }
            series.push(Series {
                label: label.clone(),
                points: mean_curve(curves),
                style: *style,
            });
            bands.push(Band {
                points: range_band(curves),
                color: style.color,
            });
        }
    }
    md += &stats_md;
    if progress_series.is_empty() && loss_series.is_empty() {
        md += "\nNo curves yet.\n";
        return Ok(md);
    }
    let panel = |title: &str, y: &str, series, bands| Panel {
        title: title.to_string(),
        x_label: "agent steps".to_string(),
        y_label: y.to_string(),
        series,
        vlines: Vec::new(),
        bands,
    };
    let chart = Chart {
        title: format!("Figure {}: {} on {track}", figure.number, figure.title),
        panels: vec![
            panel("reward loss", "reward loss", loss_series, loss_bands),
            panel(
                "evaluation progress",
                "progress (laps)",
                progress_series,
                progress_bands,
            ),
        ],
    };
    let chart = if synthetic { chart.synthetic() } else { chart };
    let stem = out
        .join("plots")
        .join(format!("figure{}-{track}", figure.number));
    let files = plot::write(&chart, &stem, &[Format::Svg, Format::Png])?;
    let rel = |p: &Path| p.strip_prefix(out).unwrap_or(p).display().to_string();
    md += &format!(
        "\n![Figure {} on {track}{marker}]({})\n",
        figure.number,
        rel(&files[0])
    );
    md += &format!(
        "([PNG]({})) Lines: seed mean; shading: seed minimum to maximum.\n",
        rel(&files[1])
    );
    Ok(md)
}

/// The figure's aggregate over its tracks: per variant, the IQM of the finished runs of all
/// tracks with its stratified-bootstrap interval, of AUC progress and of final reward loss.
fn across_tracks(figure: &Figure, members: &[&Summary]) -> String {
    let tracks = tracks_of(members);
    let synthetic = members.iter().any(|s| s.synthetic.is_some());
    let mut md = format!(
        "\n### Across tracks{}\n\nIQM over the finished runs of {} pooled [95 % stratified bootstrap interval] (n runs):\n\n\
         | variant | IQM of AUC progress | IQM of final reward loss |\n|---|---:|---:|\n",
        if synthetic { " (SYNTHETIC DATA)" } else { "" },
        tracks.join(", ")
    );
    for (label, _, runs) in variants(figure, members) {
        // One task per track: the finished seeds' numbers on it.
        let per_track = |f: &dyn Fn(&RunMetrics) -> Option<f64>| -> Vec<Vec<f64>> {
            tracks
                .iter()
                .map(|t| {
                    let on: Vec<&Summary> =
                        runs.iter().copied().filter(|s| s.run.track == *t).collect();
                    finished(&on)
                        .iter()
                        .filter_map(|s| f(&RunMetrics::of(s)))
                        .collect()
                })
                .collect()
        };
        let auc = stratified_iqm_ci(&per_track(&|m| m.auc_progress));
        let loss = stratified_iqm_ci(&per_track(&|m| m.final_reward_loss));
        md += &format!(
            "| {label} | {} | {} |\n",
            cell(auc.as_ref(), 3),
            cell(loss.as_ref(), 3)
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_curve_cuts_to_the_shortest_seed() {
        let a = vec![(0.0, 1.0), (10.0, 2.0), (20.0, 3.0)];
        let b = vec![(0.0, 3.0), (10.0, 4.0)];
        assert_eq!(
            mean_curve(&[a.clone(), b.clone()]),
            [(0.0, 2.0), (10.0, 3.0)]
        );
        assert_eq!(
            range_band(&[a.clone(), b]),
            [(0.0, 1.0, 3.0), (10.0, 2.0, 4.0)]
        );
        assert!(range_band(&[a]).is_empty(), "one seed has no spread");
    }
}
