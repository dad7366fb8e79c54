//! Table 5's rows and cells: the paper's table as data, which methods this project builds, and
//! how a cell of ours is made from one or several seeds' peaks.

use anyhow::bail;
use eval::stats::mean_ci;
use eval::Peak;

use super::racecar_gym::RacecarGym;
use crate::classical::TRACKS;
use crate::records::MODEL_FREE;

/// The paper's Table 5 as data (numbers as printed, without thousands separators).
pub(super) const PAPER: &str = include_str!("../../../experiments/paper/table5.csv");

/// Method families, the values of `--only`.
pub(super) const FAMILIES: [&str; 5] = [
    "classical",
    "dreamer",
    "model-based",
    "model-free",
    "proposed",
];

/// One method's cell for one track: step at peak and progress at peak, as text, and for a
/// learned method the seeds behind them.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Cell {
    /// Step at peak (a seed mean for several seeds), digits only.
    pub step: String,
    /// Progress at peak (a seed mean for several seeds).
    pub progress: String,
    /// How many seeds' peaks the cell is over; `None` for the paper's and the classical
    /// drivers' cells, which are not over seeds.
    pub seeds: Option<usize>,
    /// Half the width of the 95 % bootstrap interval of the step's seed mean (two seeds or more).
    pub step_half: Option<f64>,
    /// Half the width of the 95 % bootstrap interval of the progress's seed mean.
    pub progress_half: Option<f64>,
}

impl Cell {
    /// The cell of a learned method over its seeds' peaks: seed means with the half-widths of
    /// their 95 % percentile-bootstrap intervals (`eval::stats::mean_ci`); `None` for no peak.
    pub fn of_peaks(peaks: &[Peak]) -> Option<Self> {
        let steps = mean_ci(&peaks.iter().map(|p| p.step as f64).collect::<Vec<_>>())?;
        let progress = mean_ci(
            &peaks
                .iter()
                .map(|p| f64::from(p.progress))
                .collect::<Vec<_>>(),
        )?;
        Some(Self {
            step: format!("{:.0}", steps.value),
            // Progress is recorded in f32: one seed's cell prints its f32 value as before.
            progress: format!("{:.4}", progress.value as f32),
            seeds: Some(peaks.len()),
            step_half: steps.half_width(),
            progress_half: progress.half_width(),
        })
    }

    /// The step as the table prints it: thousands separated, `± half` with an interval, `(n=k)`
    /// for a learned cell.
    pub fn step_text(&self) -> String {
        let half = self.step_half.map_or(String::new(), |h| {
            format!(" ± {}", thousands(&format!("{h:.0}")))
        });
        format!("{}{half}{}", thousands(&self.step), self.seeds_text())
    }

    /// The progress as the table prints it, like [`Cell::step_text`].
    pub fn progress_text(&self) -> String {
        let half = self
            .progress_half
            .map_or(String::new(), |h| format!(" ± {h:.4}"));
        format!("{}{half}{}", self.progress, self.seeds_text())
    }

    fn seeds_text(&self) -> String {
        self.seeds.map_or(String::new(), |n| format!(" (n={n})"))
    }
}

/// `2963040` → `2,963,040` (as the paper prints step counts); other text unchanged.
pub(super) fn thousands(s: &str) -> String {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return s.to_string();
    }
    // Groups of three from the right.
    let rev: Vec<char> = s.chars().rev().collect();
    let groups: Vec<String> = rev.chunks(3).map(|g| g.iter().rev().collect()).collect();
    groups.into_iter().rev().collect::<Vec<_>>().join(",")
}

/// One row of the output table.
pub(super) struct Row {
    /// The method's name in the paper's table.
    pub method: String,
    /// Its family ([`FAMILIES`], or "other").
    pub family: &'static str,
    /// Evaluated, trained, not run or not implemented.
    pub status: &'static str,
    /// Ours per column track, `None` when not measured.
    pub ours: Vec<Option<Cell>>,
    /// The paper's per column track, `None` for methods or tracks the paper does not report.
    pub paper: Vec<Option<Cell>>,
    /// Per column track, the seed-0 run's shipped policy driven in racecar_gym
    /// ([`super::racecar_gym`]), `None` where no transfer record names it.
    pub racecar_gym: Vec<Option<RacecarGym>>,
}

/// Dreamer methods of the paper's table that this project builds, whatever runs exist (the
/// model-free ones, built by the `model-free` crate, are [`MODEL_FREE`]).
pub(super) const BUILT: [&str; 7] = [
    "dreamerv1+lidar",
    "dreamerv1+lidaroccupancy",
    "dreamerv2+lidar",
    "dreamerv2+lidaroccupancy",
    "dreamerv3+lidar",
    "dreamerv3+lidaroccupancy",
    "proposed method",
];

/// The model-based baselines this project builds (`model-free train --config mbpo`, the `pilco`
/// binary); their rows say "not run" until a record of them is read.
const MODEL_BASED: [&str; 2] = ["mbpo", "pilco"];

/// Whether this project builds `method` (a Dreamer row of [`BUILT`], a model-free baseline of
/// [`MODEL_FREE`] or a model-based one of [`MODEL_BASED`]).
pub(super) fn is_built(method: &str) -> bool {
    BUILT.contains(&method) || MODEL_FREE.contains(&method) || MODEL_BASED.contains(&method)
}

/// The family of a method of the paper's table.
pub(super) fn family(method: &str) -> &'static str {
    match method {
        m if m.starts_with("dreamer") => "dreamer",
        "mbpo" | "pilco" => "model-based",
        "d4pg" | "mpo" | "ppo" | "sac" => "model-free",
        "proposed method" => "proposed",
        _ => "other",
    }
}

/// Parses [`PAPER`] into rows without our numbers, with columns for `tracks` (the paper's cells
/// where a column is one of the paper's tracks).
pub(super) fn paper_rows(tracks: &[String]) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (i, line) in PAPER.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 7 {
            bail!("experiments/paper/table5.csv:{}: expected 7 fields", i + 1);
        }
        let cell = |name: &String| {
            let t = TRACKS.iter().position(|t| t == name)?;
            Some(Cell {
                step: f[1 + 2 * t].to_string(),
                progress: f[2 + 2 * t].to_string(),
                ..Cell::default()
            })
        };
        rows.push(Row {
            method: f[0].to_string(),
            family: family(f[0]),
            status: if is_built(f[0]) {
                "not run"
            } else {
                "not implemented"
            },
            ours: vec![None; tracks.len()],
            paper: tracks.iter().map(cell).collect(),
            racecar_gym: vec![None; tracks.len()],
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_counts_get_thousands_separators() {
        assert_eq!(thousands("2963040"), "2,963,040");
        assert_eq!(thousands("260280"), "260,280");
        assert_eq!(thousands("0"), "0");
        assert_eq!(thousands("1.3090"), "1.3090");
    }

    #[test]
    fn a_cell_over_seeds_prints_its_interval_and_seed_count() {
        let peak = |step, progress| Peak { step, progress };
        let one = Cell::of_peaks(&[peak(316_605, 1.7129)]).unwrap();
        assert_eq!(
            (one.step_text(), one.progress_text()),
            ("316,605 (n=1)".into(), "1.7129 (n=1)".into())
        );
        let three = Cell::of_peaks(&[peak(1000, 1.0), peak(2000, 2.0), peak(3000, 1.5)]).unwrap();
        assert_eq!(
            (three.step.as_str(), three.progress.as_str(), three.seeds),
            ("2000", "1.5000", Some(3))
        );
        let half = three.step_half.unwrap();
        assert!(half > 0.0 && half <= 1000.0, "{half}");
        assert!(three.step_text().starts_with("2,000 ± ") && three.step_text().ends_with(" (n=3)"));
        assert!(
            three.progress_text().starts_with("1.5000 ± 0."),
            "{}",
            three.progress_text()
        );
        assert_eq!(Cell::of_peaks(&[]), None);
        // The paper's cells are not over seeds: their text is the number alone.
        let paper = Cell {
            step: "2963040".into(),
            progress: "1.1557".into(),
            ..Cell::default()
        };
        assert_eq!(
            (paper.step_text(), paper.progress_text()),
            ("2,963,040".into(), "1.1557".into())
        );
    }
}
