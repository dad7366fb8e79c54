//! The ablation grid: input x cell x divergence x track x seed, and `--only` filters on it.

use anyhow::{bail, Context};

/// The paper's three observation encodings (`model.obs`).
pub const INPUTS: [&str; 3] = ["lidar", "lidaroccupancy", "polarbarchart"];
/// The two recurrent cells (`rssm.cell`).
pub const CELLS: [&str; 2] = ["gru", "ls3c"];
/// The three prior-posterior divergences (`rssm.divergence`).
pub const DIVERGENCES: [&str; 3] = ["kl", "hellinger", "dcd"];
/// The paper's three tracks, the grid's tracks unless `--tracks` names others.
pub const TRACKS: [&str; 3] = ["austria", "columbia", "treitlstrasse"];

/// A track of the grid: its name, used in run directory names and by `--only track=`, and the
/// `--track` value `dreamer` gets (the name itself for a shipped track, else the map's path).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct GridTrack {
    /// Name: a shipped track's, or a user map's file stem.
    pub name: String,
    /// The `--track` value for `dreamer train`.
    pub arg: String,
    /// Its `--start` value (a ROS map's start pose), if any.
    pub start: Option<String>,
}

impl GridTrack {
    /// A shipped track by name.
    pub fn shipped(name: &str) -> Self {
        GridTrack {
            name: name.into(),
            arg: name.into(),
            start: None,
        }
    }
}

/// The paper's three tracks as grid tracks.
pub fn paper_tracks() -> Vec<GridTrack> {
    TRACKS.iter().map(|t| GridTrack::shipped(t)).collect()
}

/// One training run of the sweep.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Run {
    /// Observation encoding.
    pub input: &'static str,
    /// Recurrent cell.
    pub cell: &'static str,
    /// Divergence.
    pub divergence: &'static str,
    /// Track name ([`GridTrack::name`]).
    pub track: String,
    /// The `--track` value for `dreamer` ([`GridTrack::arg`]).
    pub track_arg: String,
    /// The `--start` value for `dreamer` ([`GridTrack::start`]).
    pub track_start: Option<String>,
    /// Seed.
    pub seed: u64,
}

impl Run {
    /// The run's directory name under the sweep's output directory. Every grid key is in it, so
    /// the 54 x seeds runs never share a directory.
    pub fn name(&self) -> String {
        format!(
            "{}-{}-{}-{}-s{}",
            self.input, self.cell, self.divergence, self.track, self.seed
        )
    }

    /// The `--set` overrides that select this grid point in the `dreamer` binary.
    pub fn sets(&self) -> [String; 3] {
        [
            format!("model.obs={}", self.input),
            format!("rssm.cell={}", self.cell),
            format!("rssm.divergence={}", self.divergence),
        ]
    }

    /// The value of grid key `key` (`input`, `cell`, `divergence`, `track`, `seed`).
    fn key(&self, key: &str) -> Option<String> {
        Some(match key {
            "input" | "obs" => self.input.to_string(),
            "cell" => self.cell.to_string(),
            "divergence" | "div" => self.divergence.to_string(),
            "track" => self.track.to_string(),
            "seed" => self.seed.to_string(),
            _ => return None,
        })
    }
}

/// The full grid on the paper's tracks, 54 x `seeds` runs, in a stable order (track outermost,
/// seed innermost).
pub fn grid(seeds: u64) -> Vec<Run> {
    grid_on(&paper_tracks(), seeds)
}

/// The grid on `tracks`: 18 x tracks x `seeds` runs, ordered as [`grid`]'s.
pub fn grid_on(tracks: &[GridTrack], seeds: u64) -> Vec<Run> {
    let mut runs = Vec::new();
    for track in tracks {
        for input in INPUTS {
            for cell in CELLS {
                for divergence in DIVERGENCES {
                    for seed in 0..seeds {
                        runs.push(Run {
                            input,
                            cell,
                            divergence,
                            track: track.name.clone(),
                            track_arg: track.arg.clone(),
                            track_start: track.start.clone(),
                            seed,
                        });
                    }
                }
            }
        }
    }
    runs
}

/// One of the paper's ablation figures: which slice of the grid it compares.
#[derive(Clone, Copy, Debug)]
pub struct Figure {
    /// The paper's figure number.
    pub number: u8,
    /// What the figure compares.
    pub title: &'static str,
    /// Whether a run belongs to the figure.
    pub contains: fn(&Run) -> bool,
}

/// The paper's Figures 4-6.
pub const FIGURES: [Figure; 3] = [
    Figure {
        number: 4,
        title: "input representations (GRU, KL)",
        contains: |r| r.cell == "gru" && r.divergence == "kl",
    },
    Figure {
        number: 5,
        title: "recurrent cells, GRU vs LS3C (KL)",
        contains: |r| r.divergence == "kl",
    },
    Figure {
        number: 6,
        title: "divergences, Hellinger vs KL vs DCD (GRU)",
        contains: |r| r.cell == "gru",
    },
];

/// A parsed `--only`: runs must match every clause; a clause is a figure (`figure4`, or `fig4`) or
/// `key=value[|value...]` over the grid keys (`input`, `cell`, `divergence`, `track`, `seed`).
#[derive(Debug, Default)]
pub struct Filter {
    clauses: Vec<Clause>,
}

#[derive(Debug)]
enum Clause {
    Figure(Figure),
    Key(String, Vec<String>),
}

impl Filter {
    /// Parses a comma list, e.g. `figure5,track=austria` or `cell=ls3c,divergence=kl|dcd`, over
    /// the paper's tracks.
    #[cfg(test)]
    pub fn parse(spec: &str) -> anyhow::Result<Self> {
        Self::parse_on(spec, &paper_tracks())
    }

    /// [`Filter::parse`] over a grid on `tracks`.
    pub fn parse_on(spec: &str, tracks: &[GridTrack]) -> anyhow::Result<Self> {
        let mut clauses = Vec::new();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            if let Some((key, values)) = part.split_once('=') {
                let key = key.trim();
                let values: Vec<String> = values.split('|').map(|v| v.trim().to_string()).collect();
                let allowed: Vec<String> = match key {
                    "input" | "obs" => INPUTS.iter().map(|s| s.to_string()).collect(),
                    "cell" => CELLS.iter().map(|s| s.to_string()).collect(),
                    "divergence" | "div" => DIVERGENCES.iter().map(|s| s.to_string()).collect(),
                    "track" => tracks.iter().map(|t| t.name.clone()).collect(),
                    "seed" => {
                        for v in &values {
                            v.parse::<u64>()
                                .with_context(|| format!("--only seed={v}: not a number"))?;
                        }
                        values.clone()
                    }
                    _ => bail!(
                        "--only: unknown key {key:?}; known: input, cell, divergence, track, seed"
                    ),
                };
                if let Some(bad) = values.iter().find(|v| !allowed.contains(v)) {
                    bail!(
                        "--only {key}={bad}: unknown value; known: {}",
                        allowed.join(", ")
                    );
                }
                clauses.push(Clause::Key(key.to_string(), values));
            } else {
                let number = part
                    .strip_prefix("figure")
                    .or_else(|| part.strip_prefix("fig"))
                    .and_then(|n| n.parse::<u8>().ok());
                let Some(figure) = number.and_then(|n| FIGURES.iter().find(|f| f.number == n))
                else {
                    bail!(
                        "--only: {part:?} is neither figure4|figure5|figure6 nor key=value \
                         (keys: input, cell, divergence, track, seed)"
                    );
                };
                clauses.push(Clause::Figure(*figure));
            }
        }
        Ok(Self { clauses })
    }

    /// Whether `run` passes every clause.
    pub fn accepts(&self, run: &Run) -> bool {
        self.clauses.iter().all(|c| match c {
            Clause::Figure(f) => (f.contains)(run),
            Clause::Key(k, values) => run.key(k).is_some_and(|v| values.contains(&v)),
        })
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;

    #[test]
    fn grid_has_54_runs_per_seed_with_unique_dirs() {
        for seeds in [1, 3] {
            let runs = grid(seeds);
            assert_eq!(runs.len(), 54 * seeds as usize);
            let names: HashSet<String> = runs.iter().map(Run::name).collect();
            assert_eq!(names.len(), runs.len(), "run dirs collide");
            let points: HashSet<_> = runs
                .iter()
                .map(|r| (r.input, r.cell, r.divergence, r.track.clone()))
                .collect();
            assert_eq!(points.len(), 54);
        }
        let r = &grid(1)[0];
        assert_eq!(r.name(), "lidar-gru-kl-austria-s0");
        assert_eq!(
            r.sets(),
            ["model.obs=lidar", "rssm.cell=gru", "rssm.divergence=kl"]
        );
    }

    fn slice(spec: &str, seeds: u64) -> Vec<Run> {
        let f = Filter::parse(spec).unwrap();
        grid(seeds).into_iter().filter(|r| f.accepts(r)).collect()
    }

    #[test]
    fn figure_filters_give_the_papers_slices() {
        let seeds = 2;
        let f4 = slice("figure4", seeds);
        assert_eq!(f4.len(), 3 * 3 * 2, "3 inputs x 3 tracks x seeds");
        assert!(f4.iter().all(|r| r.cell == "gru" && r.divergence == "kl"));
        let inputs: HashSet<_> = f4.iter().map(|r| r.input).collect();
        assert_eq!(inputs.len(), 3);

        let f5 = slice("figure5", seeds);
        assert_eq!(f5.len(), 3 * 2 * 3 * 2, "inputs x cells x tracks x seeds");
        assert!(f5.iter().all(|r| r.divergence == "kl"));

        let f6 = slice("fig6", seeds);
        assert_eq!(
            f6.len(),
            3 * 3 * 3 * 2,
            "inputs x divergences x tracks x seeds"
        );
        assert!(f6.iter().all(|r| r.cell == "gru"));

        // Figure 4 is the intersection of Figures 5 and 6.
        assert_eq!(slice("figure5,figure6", seeds), f4);
    }

    #[test]
    fn key_filters_combine() {
        let runs = slice("cell=ls3c,track=austria", 1);
        assert_eq!(runs.len(), 3 * 3);
        assert!(runs
            .iter()
            .all(|r| r.cell == "ls3c" && r.track == "austria"));
        assert_eq!(slice("divergence=kl|dcd,seed=1", 2).len(), 3 * 2 * 2 * 3);
        assert_eq!(slice("", 1).len(), 54);
    }

    #[test]
    fn bad_filters_are_errors() {
        for bad in ["figure7", "cell=lstm", "colour=red", "seed=x", "gru"] {
            assert!(Filter::parse(bad).is_err(), "{bad} accepted");
        }
    }
}
