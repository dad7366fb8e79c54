//! `cargo xtask table5 --budget STEPS`: trains the learned rows of Table 5 that `--only` asks
//! for (`dreamer`: DreamerV1, V2, V3 on lidar and lidaroccupancy; `proposed`: the proposed
//! method; `model-free`: PPO, SAC, D4PG, MPO) at that budget, seed 0, on each track, before the
//! table is filled from the runs.
//!
//! A Dreamer-family row is a preset plus the `--set` keys of its input, cell and divergence: the
//! `-cpu` presets by default (an hour-scale run per row on a laptop), the reference presets
//! (`paper`, `dreamerv2`, `dreamerv3`) with `--reference`. A model-free row is its algorithm's
//! preset (`ppo`, `sac`, `d4pg`, `mpo`: the paper's or the tuned hyperparameters, one size for
//! both). Runs go to `--train-dir/<row>-<track>-s0`; a finished one is skipped and an
//! interrupted one resumed, so rerunning the command continues where it stopped. The runs are
//! processes of the `dreamer` or `model-free` binary on `--jobs` workers, the local pool of
//! `cargo xtask ablate`.

use std::path::{Path, PathBuf};

use anyhow::bail;

use crate::ablate::exec::{self, Job, Settings, State, WorkspaceBin};
use crate::ablate::grid::Run;

/// The binary that trains a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trainer {
    /// `dreamer train`, the preset plus the row's input, cell and divergence as `--set` keys.
    Dreamer,
    /// `model-free train`, the preset alone.
    ModelFree,
}

impl Trainer {
    /// The workspace binary.
    fn bin(self) -> WorkspaceBin {
        match self {
            Trainer::Dreamer => exec::DREAMER,
            Trainer::ModelFree => exec::MODEL_FREE,
        }
    }
}

/// One learned row of Table 5 as a training configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowRun {
    /// The Table 5 method.
    pub method: &'static str,
    /// The `--only` family that trains it.
    pub family: &'static str,
    /// The binary that trains it.
    pub trainer: Trainer,
    /// The laptop-sized preset.
    pub cpu_preset: &'static str,
    /// The reference-sized preset.
    pub reference_preset: &'static str,
    /// `model.obs` (a model-free row: the LiDAR scan it observes; not passed).
    pub obs: &'static str,
    /// `rssm.cell` (a model-free row: `mlp`, its networks; not passed).
    pub cell: &'static str,
    /// `rssm.divergence` (a model-free row: `none`; not passed).
    pub divergence: &'static str,
}

const fn row(
    method: &'static str,
    family: &'static str,
    (cpu_preset, reference_preset): (&'static str, &'static str),
    (obs, cell, divergence): (&'static str, &'static str, &'static str),
) -> RowRun {
    RowRun {
        method,
        family,
        trainer: Trainer::Dreamer,
        cpu_preset,
        reference_preset,
        obs,
        cell,
        divergence,
    }
}

/// A model-free row: `algo` is the method's name and its preset.
const fn model_free(algo: &'static str) -> RowRun {
    RowRun {
        method: algo,
        family: "model-free",
        trainer: Trainer::ModelFree,
        cpu_preset: algo,
        reference_preset: algo,
        obs: "lidar",
        cell: "mlp",
        divergence: "none",
    }
}

/// Every learned row of the table this project builds, in the paper's order.
pub const ROWS: [RowRun; 11] = [
    row(
        "dreamerv1+lidar",
        "dreamer",
        ("cpu", "paper"),
        ("lidar", "gru", "kl"),
    ),
    row(
        "dreamerv1+lidaroccupancy",
        "dreamer",
        ("cpu", "paper"),
        ("lidaroccupancy", "gru", "kl"),
    ),
    row(
        "dreamerv2+lidar",
        "dreamer",
        ("dreamerv2-cpu", "dreamerv2"),
        ("lidar", "gru", "kl"),
    ),
    row(
        "dreamerv2+lidaroccupancy",
        "dreamer",
        ("dreamerv2-cpu", "dreamerv2"),
        ("lidaroccupancy", "gru", "kl"),
    ),
    row(
        "dreamerv3+lidar",
        "dreamer",
        ("dreamerv3-cpu", "dreamerv3"),
        ("lidar", "gru", "kl"),
    ),
    row(
        "dreamerv3+lidaroccupancy",
        "dreamer",
        ("dreamerv3-cpu", "dreamerv3"),
        ("lidaroccupancy", "gru", "kl"),
    ),
    model_free("d4pg"),
    model_free("mpo"),
    model_free("ppo"),
    model_free("sac"),
    row(
        "proposed method",
        "proposed",
        ("cpu", "paper"),
        ("polarbarchart", "ls3c", "dcd"),
    ),
];

/// A track to train on: its name, the `--track` value and the `--start` value.
#[derive(Clone, Debug)]
pub struct TrainTrack {
    /// The track's name (the table's column).
    pub name: String,
    /// `--track`.
    pub arg: String,
    /// `--start`, for a ROS map without a start pose.
    pub start: Option<String>,
}

/// One planned run: its row, preset and job.
#[derive(Clone, Debug)]
pub struct Planned {
    /// The row it fills.
    pub row: RowRun,
    /// The preset it trains.
    pub preset: &'static str,
    /// The `dreamer` job.
    pub job: Job,
}

/// The runs of the rows of `families` on `tracks`, under `train_dir`.
pub fn plan(
    families: &[String],
    tracks: &[TrainTrack],
    reference: bool,
    train_dir: &Path,
) -> Vec<Planned> {
    let mut out = Vec::new();
    for r in ROWS
        .iter()
        .filter(|r| families.iter().any(|f| f == r.family))
    {
        for t in tracks {
            let preset = if reference {
                r.reference_preset
            } else {
                r.cpu_preset
            };
            let slug = r.method.replace([' ', '+'], "-");
            let dir = train_dir.join(format!("{slug}-{}-s0", t.name));
            let resume = exec::state(&dir) == State::Interrupted;
            let run = Run {
                input: r.obs,
                cell: r.cell,
                divergence: r.divergence,
                track: t.name.clone(),
                track_arg: t.arg.clone(),
                track_start: t.start.clone(),
                seed: 0,
            };
            out.push(Planned {
                row: *r,
                preset,
                job: Job { run, dir, resume },
            });
        }
    }
    out
}

/// What a training pass did: the runs that failed, by name with the reason.
pub struct Trained {
    /// Runs trained (or continued) in this pass.
    pub ran: usize,
    /// Runs already finished before it.
    pub skipped: usize,
    /// `(run directory, why)` of each failure.
    pub failed: Vec<(PathBuf, String)>,
}

/// Trains every unfinished planned run at `budget` agent steps with `jobs` workers and
/// `threads` compute threads each. A failing run is reported and does not stop the others.
///
/// # Errors
/// When a binary the runs need (`dreamer`, `model-free`) cannot be found or built.
pub fn train(
    planned: &[Planned],
    budget: u64,
    (jobs, threads): (usize, usize),
    logs: &Path,
) -> anyhow::Result<Trained> {
    if budget == 0 {
        bail!("--budget 0: a training budget must be at least one agent step");
    }
    let mut done = Trained {
        ran: 0,
        skipped: 0,
        failed: Vec::new(),
    };
    let mut groups: Vec<(Trainer, &str)> = Vec::new();
    for p in planned {
        if !groups.contains(&(p.row.trainer, p.preset)) {
            groups.push((p.row.trainer, p.preset));
        }
    }
    let mut bins: Vec<(Trainer, PathBuf)> = Vec::new();
    for (trainer, preset) in groups {
        let of_group = |p: &&Planned| p.row.trainer == trainer && p.preset == preset;
        let todo: Vec<Job> = planned
            .iter()
            .filter(of_group)
            .filter(|p| exec::state(&p.job.dir) != State::Done)
            .map(|p| p.job.clone())
            .collect();
        done.skipped += planned.iter().filter(of_group).count() - todo.len();
        if todo.is_empty() {
            continue;
        }
        // Each binary is located (and built) once, and only when a run needs it.
        let bin = match bins.iter().find(|(t, _)| *t == trainer) {
            Some((_, bin)) => bin.clone(),
            None => {
                let bin = exec::workspace_bin(trainer.bin(), true)?;
                bins.push((trainer, bin.clone()));
                bin
            }
        };
        let settings = settings(trainer, bin, preset, budget, threads);
        // One log folder per preset: the live logs are named by grid point, which two presets
        // share.
        let out = logs.join(preset);
        for o in exec::run_local(&todo, &settings, &out, jobs) {
            done.ran += 1;
            if let Err(why) = o.result {
                done.failed.push((o.log, why));
            }
        }
    }
    Ok(done)
}

/// What the runs of one trainer and preset share.
fn settings(trainer: Trainer, bin: PathBuf, preset: &str, budget: u64, threads: usize) -> Settings {
    Settings {
        bin,
        config: PathBuf::from(preset),
        budget: Some(budget),
        threads,
        grid_keys: trainer == Trainer::Dreamer,
    }
}

/// The command line of a planned run, for `--dry-run`.
pub fn command_line(p: &Planned, budget: u64, threads: usize) -> String {
    let name = p.row.trainer.bin().bin;
    let settings = settings(
        p.row.trainer,
        PathBuf::from(name),
        p.preset,
        budget,
        threads,
    );
    let mut words = vec![name.to_string()];
    words.extend(exec::args(&p.job, &settings));
    words.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn austria() -> Vec<TrainTrack> {
        vec![TrainTrack {
            name: "austria".into(),
            arg: "austria".into(),
            start: None,
        }]
    }

    #[test]
    fn the_dreamer_family_plans_six_rows_per_track_and_proposed_one() {
        let dir = Path::new("/nonexistent/table5-runs");
        let dreamer = plan(&["dreamer".into()], &austria(), false, dir);
        let methods: Vec<&str> = dreamer.iter().map(|p| p.row.method).collect();
        assert_eq!(methods.len(), 6);
        assert!(methods.iter().all(|m| m.starts_with("dreamerv")));
        let v3 = dreamer
            .iter()
            .find(|p| p.row.method == "dreamerv3+lidaroccupancy")
            .unwrap();
        assert_eq!(v3.preset, "dreamerv3-cpu");
        assert_eq!(v3.job.dir, dir.join("dreamerv3-lidaroccupancy-austria-s0"));
        assert!(!v3.job.resume);
        let line = command_line(v3, 60_000, 1);
        for part in [
            "train --config dreamerv3-cpu",
            "--track austria",
            "--seed 0",
            "--steps 60000",
            "--set model.obs=lidaroccupancy",
            "--threads 1",
        ] {
            assert!(line.contains(part), "{line}");
        }
        let reference = plan(&["proposed".into()], &austria(), true, dir);
        assert_eq!(reference.len(), 1);
        assert_eq!(reference[0].preset, "paper");
        assert!(command_line(&reference[0], 5, 2).contains("--set rssm.divergence=dcd"));
        assert!(plan(&["classical".into()], &austria(), false, dir).is_empty());
    }

    #[test]
    fn the_model_free_family_plans_its_four_algorithms_without_grid_keys() {
        let dir = Path::new("/nonexistent/table5-runs");
        let mut tracks = austria();
        tracks.push(TrainTrack {
            name: "my_lab".into(),
            arg: "maps/my_lab.yaml".into(),
            start: Some("1,2,0.5".into()),
        });
        for reference in [false, true] {
            let planned = plan(&["model-free".into()], &tracks, reference, dir);
            let methods: Vec<&str> = planned.iter().map(|p| p.row.method).collect();
            assert_eq!(
                methods,
                ["d4pg", "d4pg", "mpo", "mpo", "ppo", "ppo", "sac", "sac"]
            );
            for p in &planned {
                assert_eq!(p.row.trainer, Trainer::ModelFree);
                assert_eq!(p.preset, p.row.method, "one preset per algorithm");
            }
        }
        let planned = plan(&["model-free".into()], &tracks, false, dir);
        let sac = planned
            .iter()
            .find(|p| p.row.method == "sac" && p.job.run.track == "my_lab")
            .unwrap();
        assert_eq!(sac.job.dir, dir.join("sac-my_lab-s0"));
        let line = command_line(sac, 5_000, 2);
        assert!(
            line.starts_with("model-free train --config sac --track maps/my_lab.yaml --seed 0"),
            "{line}"
        );
        for part in ["--start 1,2,0.5", "--steps 5000", "--threads 2"] {
            assert!(line.contains(part), "{line}");
        }
        // The model-free binary has no model.obs / rssm keys: passing them would fail the run.
        assert!(!line.contains("--set"), "{line}");
        // Families mix: the Dreamer rows keep their keys beside the model-free ones.
        let both = plan(
            &["proposed".into(), "model-free".into()],
            &austria(),
            false,
            dir,
        );
        assert_eq!(both.len(), 5);
        let proposed = both
            .iter()
            .find(|p| p.row.method == "proposed method")
            .unwrap();
        assert!(command_line(proposed, 5, 1).starts_with("dreamer train --config cpu"));
        assert!(command_line(proposed, 5, 1).contains("--set rssm.cell=ls3c"));
    }

    #[test]
    fn a_zero_budget_is_refused_before_any_binary_is_built() {
        let planned = plan(
            &["model-free".into()],
            &austria(),
            false,
            Path::new("/nonexistent"),
        );
        let err = train(&planned, 0, (1, 1), Path::new("/nonexistent/logs"))
            .err()
            .unwrap();
        assert!(err.to_string().contains("--budget 0"), "{err}");
    }
}
