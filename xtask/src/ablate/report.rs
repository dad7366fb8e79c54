//! Reading the sweep's run directories back and writing `report.md` with the paper's Figures 4-6
//! as tables and plots.

use std::path::{Path, PathBuf};

use eval::plot::{self, Chart, Dash, Format, LineStyle, Panel, Series};
use eval::{CurvePoint, PeakAggregate, RunDir, Stats};
use serde::Deserialize;

use super::exec::{state, State};
use super::grid::{Figure, Run, CELLS, DIVERGENCES, FIGURES, INPUTS};

/// Rounds of reward loss before a round that form its reference window; earlier rounds (the
/// window not full yet) are never spikes.
pub const SPIKE_WINDOW: usize = 10;
/// How far above the window's median a reward loss must be to be a spike.
pub const SPIKE_FACTOR: f64 = 1.5;

/// Counts the reward-loss spikes of a training curve (one value per training round).
///
/// Round `t` (for `t >= SPIKE_WINDOW`) is *above* when its loss exceeds `SPIKE_FACTOR` times the
/// median of the `SPIKE_WINDOW` rounds before it. A **spike** is a maximal run of consecutive
/// above rounds: a burst counts once, however many rounds it lasts. The paper reads such peaks
/// as the world model's reward prediction collapsing (Figure 6's discussion), so the number is a
/// count of collapses, not of rounds.
pub fn count_spikes(loss: &[f64]) -> usize {
    let mut spikes = 0;
    let mut in_spike = false;
    for t in SPIKE_WINDOW..loss.len() {
        let mut window: Vec<f64> = loss[t - SPIKE_WINDOW..t].to_vec();
        window.sort_by(f64::total_cmp);
        let median = 0.5 * (window[(SPIKE_WINDOW - 1) / 2] + window[SPIKE_WINDOW / 2]);
        let above = loss[t] > SPIKE_FACTOR * median;
        if above && !in_spike {
            spikes += 1;
        }
        in_spike = above;
    }
    spikes
}

/// The fields of a `metrics.jsonl` line the report reads; others are ignored.
#[derive(Deserialize)]
pub struct MetricsLine {
    /// Environment steps so far.
    pub step: u64,
    /// Seconds since the run started.
    #[serde(default)]
    pub wall_s: Option<f64>,
    /// The round's losses.
    #[serde(default)]
    pub loss: Losses,
}

/// The losses of one training round the report reads.
#[derive(Deserialize, Default)]
pub struct Losses {
    /// The world model's reward loss; `null` when it was not finite.
    #[serde(default)]
    pub reward: Option<f64>,
}

/// What one run's directory holds, for the report.
#[derive(Debug)]
pub struct Summary {
    /// The grid point.
    pub run: Run,
    /// On-disk state.
    pub state: State,
    /// Its evaluation curve.
    pub curve: Vec<CurvePoint>,
    /// `(step, reward loss)` per training round.
    pub reward_loss: Vec<(u64, f64)>,
    /// The last metrics line's `(step, wall_s)`, for speed estimates.
    pub last: Option<(u64, f64)>,
    /// What made the records, when they are made up (the run's `SYNTHETIC` marker).
    pub synthetic: Option<String>,
    /// Why the directory could not be read, if it could not.
    pub error: Option<String>,
}

impl Summary {
    /// Reads the run directory `dir` of `run`; a missing or unreadable one gives an empty summary
    /// that says why.
    pub fn read(run: &Run, dir: &Path) -> Self {
        let mut s = Self {
            run: run.clone(),
            state: state(dir),
            curve: Vec::new(),
            reward_loss: Vec::new(),
            last: None,
            synthetic: None,
            error: None,
        };
        if s.state == State::New {
            return s;
        }
        let read = || -> Result<_, eval::EvalError> {
            let rd = RunDir::open(dir)?;
            Ok((
                rd.eval_curve()?,
                rd.read_metrics::<MetricsLine>()?,
                rd.synthetic()?,
            ))
        };
        match read() {
            Ok((curve, metrics, synthetic)) => {
                s.curve = curve;
                s.synthetic = synthetic;
                s.reward_loss = metrics
                    .records
                    .iter()
                    .filter_map(|m| Some((m.step, m.loss.reward.filter(|r| r.is_finite())?)))
                    .collect();
                s.last = metrics
                    .records
                    .last()
                    .and_then(|m| Some((m.step, m.wall_s?)));
            }
            Err(e) => s.error = Some(e.to_string()),
        }
        s
    }

    /// Progress of the last evaluation.
    pub fn final_progress(&self) -> Option<f64> {
        self.curve.last().map(|p| f64::from(p.progress))
    }

    /// Reward-loss spikes ([`count_spikes`]).
    pub fn spikes(&self) -> usize {
        let loss: Vec<f64> = self.reward_loss.iter().map(|p| p.1).collect();
        count_spikes(&loss)
    }
}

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

/// Writes `<out>/report.md` and the figures' plots under `<out>/plots/`; returns the report path.
/// `summaries` are the runs of the sweep (a filtered sweep reports only its slice).
pub fn write(out: &Path, summaries: &[Summary], notes: &str) -> anyhow::Result<PathBuf> {
    let mut md = String::from("# Ablations: the paper's Figures 4–6\n\n");
    md += notes;
    md += &format!(
        "\nPer figure and track: final progress (last evaluation), progress at peak and step at \
         peak (`eval::peak`: the first step of the best evaluation), mean over seeds with the \
         range in brackets, and reward-loss spikes summed over seeds (a spike is a burst of \
         training rounds whose reward loss exceeds {SPIKE_FACTOR} x the median of the \
         {SPIKE_WINDOW} rounds before it). Plots show the seed mean.\n"
    );
    let done = summaries.iter().filter(|s| s.state == State::Done).count();
    md += &format!("\nRuns: {} selected, {done} done.\n", summaries.len());
    md += &format!("\n{}\n", eval::Provenance::capture());
    let synthetic: Vec<&Summary> = summaries.iter().filter(|s| s.synthetic.is_some()).collect();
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
        // The sweep's tracks in grid order (the paper's three unless `--tracks` named others).
        let mut tracks: Vec<&str> = Vec::new();
        for s in &members {
            if !tracks.contains(&s.run.track.as_str()) {
                tracks.push(&s.run.track);
            }
        }
        for track in tracks {
            let on_track: Vec<&Summary> = members
                .iter()
                .copied()
                .filter(|s| s.run.track == track)
                .collect();
            if on_track.is_empty() {
                continue;
            }
            md += &figure_track(out, figure, track, &on_track)?;
        }
    }
    std::fs::create_dir_all(out)?;
    let path = out.join("report.md");
    std::fs::write(&path, md)?;
    Ok(path)
}

/// One figure's table and plot for one track.
fn figure_track(
    out: &Path,
    figure: &Figure,
    track: &str,
    runs: &[&Summary],
) -> anyhow::Result<String> {
    // Variants in grid order: input, then cell or divergence.
    let mut variants: Vec<(String, LineStyle)> = Vec::new();
    for input in INPUTS {
        for cell in CELLS {
            for divergence in DIVERGENCES {
                if let Some(s) = runs.iter().find(|s| {
                    s.run.input == input && s.run.cell == cell && s.run.divergence == divergence
                }) {
                    let v = variant(figure, &s.run);
                    if !variants.iter().any(|(l, _)| *l == v.0) {
                        variants.push(v);
                    }
                }
            }
        }
    }
    let synthetic = runs.iter().any(|s| s.synthetic.is_some());
    let marker = if synthetic { " (SYNTHETIC DATA)" } else { "" };
    let mut md = format!(
        "\n### {track}{marker}\n\n| variant | seeds done | final progress | progress at peak | step at peak | reward-loss spikes |\n|---|---:|---:|---:|---:|---:|\n"
    );
    let (mut loss_series, mut progress_series) = (Vec::new(), Vec::new());
    for (label, style) in &variants {
        let seeds: Vec<&&Summary> = runs
            .iter()
            .filter(|s| variant(figure, &s.run).0 == *label)
            .collect();
        let curves: Vec<&[CurvePoint]> = seeds.iter().map(|s| s.curve.as_slice()).collect();
        let agg = PeakAggregate::of_curves(&curves);
        let finals = Stats::of(seeds.iter().filter_map(|s| s.final_progress()));
        let spikes: usize = seeds.iter().map(|s| s.spikes()).sum();
        let n_done = seeds.iter().filter(|s| s.state == State::Done).count();
        md += &format!(
            "| {label} | {n_done}/{} | {} | {} | {} | {spikes} |\n",
            seeds.len(),
            fmt_stats(finals, 3),
            fmt_stats(agg.as_ref().map(|a| a.progress), 3),
            fmt_stats(agg.as_ref().map(|a| a.step), 0),
        );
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
        if !progress.is_empty() {
            progress_series.push(Series {
                label: label.clone(),
                points: mean_curve(&progress),
                style: *style,
            });
        }
        if !loss.is_empty() {
            loss_series.push(Series {
                label: label.clone(),
                points: mean_curve(&loss),
                style: *style,
            });
        }
    }
    if progress_series.is_empty() && loss_series.is_empty() {
        md += "\nNo curves yet.\n";
        return Ok(md);
    }
    let panel = |title: &str, y: &str, series| Panel {
        title: title.to_string(),
        x_label: "env steps".to_string(),
        y_label: y.to_string(),
        series,
        vlines: Vec::new(),
        bands: Vec::new(),
    };
    let chart = Chart {
        title: format!("Figure {}: {} on {track}", figure.number, figure.title),
        panels: vec![
            panel("reward loss", "reward loss", loss_series),
            panel("evaluation progress", "progress (laps)", progress_series),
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
    md += &format!("([PNG]({}))\n", rel(&files[1]));
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spikes_count_bursts_above_the_running_median() {
        // A flat curve around 1.0 with small noise: no spike.
        let mut loss: Vec<f64> = (0..40).map(|t| 1.0 + 0.05 * ((t % 3) as f64)).collect();
        assert_eq!(count_spikes(&loss), 0);
        // A one-round spike at 15 and a three-round burst at 25..28: two spikes.
        loss[15] = 2.0;
        for l in &mut loss[25..28] {
            *l = 3.0;
        }
        assert_eq!(count_spikes(&loss), 2);
        // Exactly at the threshold (1.5 x median 1.05) is not above it; just over is.
        let mut edge = vec![1.05; 12];
        edge[11] = SPIKE_FACTOR * 1.05;
        assert_eq!(count_spikes(&edge), 0);
        edge[11] += 1e-9;
        assert_eq!(count_spikes(&edge), 1);
        // A spike inside the first window is not counted: there is no reference yet.
        let mut early = vec![1.0; 20];
        early[3] = 10.0;
        assert_eq!(count_spikes(&early), 0);
        assert_eq!(count_spikes(&[]), 0);
    }

    #[test]
    fn a_falling_curve_has_no_spikes() {
        // Early training: the loss drops fast, which must not read as spikes.
        let loss: Vec<f64> = (0..100)
            .map(|t| 0.92 + 5.0 * (-(t as f64) / 10.0).exp())
            .collect();
        assert_eq!(count_spikes(&loss), 0);
    }

    #[test]
    fn mean_curve_cuts_to_the_shortest_seed() {
        let a = vec![(0.0, 1.0), (10.0, 2.0), (20.0, 3.0)];
        let b = vec![(0.0, 3.0), (10.0, 4.0)];
        assert_eq!(mean_curve(&[a, b]), [(0.0, 2.0), (10.0, 3.0)]);
    }
}
