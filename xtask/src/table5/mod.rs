//! `cargo xtask table5`: the paper's Table 5 with our numbers beside the paper's.
//!
//! Every row of the paper's table is listed; methods this project has not built yet are marked
//! "not implemented", built methods without a run "not run", both with empty cells for our
//! numbers. The Dreamer rows that are points of the
//! ablation grid (DreamerV1 + lidar / lidaroccupancy, the proposed method) take their numbers
//! from the runs of `cargo xtask ablate` where those exist; the model-free rows (PPO, SAC,
//! D4PG, MPO) from `model-free train` records. Our classical drivers are evaluated with
//! the paper's protocol and added below the paper's rows. Writes `table5.md` and `table5.csv` to
//! the output directory.
//!
//! The flags are [`Table5Flags`]. Learned steps are simulator steps of 0.01 s, the paper's unit.
//! Figure 7 is written beside the tables where any method has a curve (seed 0).
//!
//! A learned cell is over the seeds of one configuration: the seed-0 run found as above and the
//! runs beside it of the same method and track with an identical `config.toml` (the newest per
//! seed); several seeds print the mean of their peaks ± half its 95 % bootstrap interval, and
//! every learned cell its seed count (`sources`, `cells`).
//!
//! A learned cell whose seed-0 run's policy was driven in PyBullet's racecar_gym
//! (`experiments/fidelity/policy_transfer.py`) also gets that progress, in the track's
//! "progress (racecar_gym)" column.
//!
//! Files: `cells` (the paper's rows, our cells), `sources` (which runs fill them), `racecar_gym`
//! (the transfer records), `classical` (the drivers' evaluations), `render` (Markdown and CSV).

mod cells;
mod classical;
mod grid_table;
mod racecar_gym;
mod render;
mod sources;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use eval::{peak, CurvePoint, EvalProtocol};
use racing_sim::Track;

use self::classical::evaluate_classical;
use crate::classical::{CONTROLLERS, TRACKS};
use crate::table5_train::{self as training, TrainTrack};
use cells::{paper_rows, Cell, Row, FAMILIES};
use render::{csv, markdown};
use sources::{fill_learned, learned_curves, sources_markdown, LearnedDirs};

/// The flags of `cargo xtask table5`.
#[derive(clap::Args, Debug)]
pub struct Table5Flags {
    /// The tracks, comma-separated: shipped names or user maps (`racing_track::TrackSource`);
    /// the paper's numbers appear in the columns of its tracks [default: the paper's three].
    #[arg(long, value_name = "NAME|PATH,...")]
    tracks: Option<String>,
    /// The start pose on a ROS map of `--tracks`.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
    /// Train the learned rows of the families run (`dreamer`, `proposed`, `model-free`) at this
    /// many agent steps first (`crate::table5_train`).
    #[arg(long, value_name = "STEPS")]
    budget: Option<u64>,
    /// Which methods to run, comma-separated: classical, dreamer, model-based, model-free,
    /// proposed [default: all].
    #[arg(long, value_name = "FAMILIES")]
    only: Option<String>,
    /// Evaluation episodes per cell.
    #[arg(long, value_name = "N", default_value_t = 5)]
    episodes: usize,
    /// Where `table5.md`, `table5.csv` and Figure 7 are written.
    #[arg(long, value_name = "DIR", default_value = "experiments/results")]
    out_dir: PathBuf,
    /// `cargo xtask ablate` runs whose grid points are Table 5 rows fill those cells first, and
    /// Figure 7 draws them [default: none: the grid runs at 30,000 agent steps, not the one-hour
    /// protocol of the committed cells; see `crate::figure7`].
    #[arg(long, value_name = "DIR")]
    ablate_dir: Option<PathBuf>,
    /// Training records that fill a learned cell no ablation run covers, the newest seed-0 run
    /// per method and track (`crate::records`).
    #[arg(
        long,
        value_name = "DIR",
        default_value = "experiments/results/dreamer"
    )]
    runs_dir: PathBuf,
    /// The same for the model-free rows: runs whose `config.toml` has `algo = "ppo" | "sac" |
    /// "d4pg" | "mpo"`.
    #[arg(
        long,
        value_name = "DIR",
        default_value = "experiments/results/model-free"
    )]
    model_free_dir: PathBuf,
    /// The same for the model-based rows: `pilco train` runs (PILCO's `[state]`, `[cost]` and
    /// `[learn]` in their `config.toml`).
    #[arg(
        long,
        value_name = "DIR",
        default_value = "experiments/results/model-based"
    )]
    model_based_dir: PathBuf,
    /// The racecar_gym transfer records (`transfer_*.json`, `experiments/fidelity/policy_transfer.py`)
    /// that fill the "progress in racecar_gym" columns.
    #[arg(long, value_name = "DIR", default_value = "experiments/fidelity/data")]
    transfer_dir: PathBuf,
    /// Where `--budget` trains its runs.
    #[arg(long, value_name = "DIR", default_value = "runs/table5")]
    train_dir: PathBuf,
    /// Training runs at once, with `--budget`.
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
    /// Threads per training run, with `--budget`.
    #[arg(long, value_name = "N", default_value_t = 1)]
    threads: usize,
    /// With `--budget`: the reference presets instead of the `-cpu` ones.
    #[arg(long)]
    reference: bool,
    /// With `--budget`: print the training runs; train nothing, write nothing.
    #[arg(long)]
    dry_run: bool,
}

/// With `--budget`, trains the learned rows `only` asks for (`dreamer`, `proposed`,
/// `model-free`) on `tracks` ([`crate::table5_train`]) and returns where their runs are; with
/// `--dry-run` only
/// prints their command lines. `None` when nothing is to be trained.
fn train_learned_rows(
    flags: &Table5Flags,
    budget: Option<u64>,
    only: &[String],
    train_tracks: &[TrainTrack],
) -> anyhow::Result<Option<PathBuf>> {
    let Some(budget) = budget else {
        return Ok(None);
    };
    let dir = flags.train_dir.clone();
    let planned = training::plan(only, train_tracks, flags.reference, &dir);
    if planned.is_empty() {
        return Ok(None);
    }
    let (jobs, threads) = (flags.jobs, flags.threads);
    for p in &planned {
        eprintln!(
            "{} on {}: {}",
            p.row.method,
            p.job.run.track,
            training::command_line(p, budget, threads)
        );
    }
    if flags.dry_run {
        eprintln!("{} runs (--dry-run: none started)", planned.len());
        return Ok(Some(dir));
    }
    let done = training::train(&planned, budget, (jobs, threads), &dir.join("logs"))?;
    eprintln!(
        "trained {} runs, {} already finished, {} failed",
        done.ran,
        done.skipped,
        done.failed.len()
    );
    for (log, why) in &done.failed {
        eprintln!("  failed: {why} (log: {})", log.display());
    }
    Ok(Some(dir))
}

/// Writes Table 5 (training its learned rows first with `--budget`).
pub fn run(flags: &Table5Flags) -> anyhow::Result<()> {
    let budget = flags.budget;
    let episodes = flags.episodes;
    let out_dir: &Path = &flags.out_dir;
    let only: Vec<String> = match &flags.only {
        Some(v) => v.split(',').map(|s| s.trim().to_string()).collect(),
        None => FAMILIES.iter().map(|s| s.to_string()).collect(),
    };
    if let Some(bad) = only.iter().find(|f| !FAMILIES.contains(&f.as_str())) {
        bail!(
            "--only: unknown family {bad:?}; known: {}",
            FAMILIES.join(", ")
        );
    }
    let protocol = EvalProtocol {
        episodes,
        ..EvalProtocol::default()
    };
    protocol.validate()?;
    // The shipped tracks need no start pose; a `--start` goes with the `--tracks` it names.
    let (specs, start): (Vec<String>, Option<&str>) = match &flags.tracks {
        None => (TRACKS.iter().map(|n| n.to_string()).collect(), None),
        Some(list) => (
            list.split(',').map(|s| s.trim().to_string()).collect(),
            flags.start.as_deref(),
        ),
    };
    let tracks: Vec<Arc<Track>> = specs
        .iter()
        .map(|spec| crate::cli::load_track(spec, start))
        .collect::<anyhow::Result<_>>()?;
    let names: Vec<String> = tracks.iter().map(|t| t.name.clone()).collect();

    let train_tracks: Vec<TrainTrack> = tracks
        .iter()
        .zip(specs)
        .map(|(t, arg)| TrainTrack {
            name: t.name.clone(),
            arg,
            start: start.map(str::to_string),
        })
        .collect();
    let trained = train_learned_rows(flags, budget, &only, &train_tracks)?;
    if flags.dry_run {
        return Ok(());
    }
    let start = Instant::now();
    let mut rows = paper_rows(&names)?;
    let mut details = Vec::new();
    if only.iter().any(|f| f == "classical") {
        let evaluations = evaluate_classical(&protocol, &tracks)?;
        for controller in CONTROLLERS {
            let mut ours = vec![None; names.len()];
            for (t, track) in names.iter().enumerate() {
                let e = evaluations
                    .iter()
                    .find(|e| e.policy_key == controller && e.track == *track)
                    .context("missing evaluation")?;
                // One evaluation at step 0: a driver that does not learn peaks there.
                let p = peak(&[CurvePoint {
                    step: 0,
                    progress: e.result.aggregate.progress.mean as f32,
                }])
                .context("non-finite progress")?;
                ours[t] = Some(Cell {
                    step: p.step.to_string(),
                    progress: format!("{:.4}", p.progress),
                    ..Cell::default()
                });
            }
            rows.push(Row {
                method: controller.to_string(),
                family: "classical",
                status: "evaluated",
                ours,
                paper: vec![None; names.len()],
                racecar_gym: vec![None; names.len()],
            });
        }
        details = evaluations;
    }
    let dirs = LearnedDirs {
        trained,
        ablate: flags.ablate_dir.clone(),
        dreamer: flags.runs_dir.clone(),
        model_free: flags.model_free_dir.clone(),
        model_based: flags.model_based_dir.clone(),
    };
    let learned = learned_curves(&dirs, &names)?;
    let sources = fill_learned(&mut rows, &learned, &names);
    let transfers = racecar_gym::TransferRecords::read(&flags.transfer_dir)?;
    racecar_gym_cells(&mut rows, &learned, &names, &transfers);
    let wall = start.elapsed().as_secs_f64();

    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let mut md = markdown(&names, &rows, &details, &protocol, budget, &only, wall);
    // The grid's rows at its own budget: from --ablate-dir, else the committed sweep.
    let grid_dir = dirs
        .ablate
        .clone()
        .unwrap_or_else(|| PathBuf::from("experiments/results/ablate"));
    md += &grid_table::section(&grid_dir, &names);
    md += &sources_markdown(&sources);
    let md_path = out_dir.join("table5.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let csv_path = out_dir.join("table5.csv");
    std::fs::write(&csv_path, csv(&names, &rows))
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let figure = crate::figure7::write(out_dir, &learned.curves, &names)?;
    print!("{md}");
    match figure.first() {
        Some(svg) => eprintln!("wrote Figure 7: {} (and PNG)", svg.display()),
        None => eprintln!(
            "no Figure 7: no learning curve under {}{} or {} (classical drivers do not learn)",
            dirs.ablate
                .as_ref()
                .map_or(String::new(), |d| format!("{}, ", d.display())),
            dirs.dreamer.display(),
            dirs.model_free.display()
        ),
    }
    eprintln!(
        "wrote {} and {} in {wall:.1} s",
        md_path.display(),
        csv_path.display()
    );
    Ok(())
}

/// Fills each learned row's racecar_gym cells from the transfer records of its seed-0 runs'
/// policies.
fn racecar_gym_cells(
    rows: &mut [Row],
    learned: &sources::Learned,
    tracks: &[String],
    transfers: &racecar_gym::TransferRecords,
) {
    for m in &learned.curves {
        let Some(row) = rows.iter_mut().find(|r| r.method == m.method) else {
            continue;
        };
        for (t, track) in tracks.iter().enumerate() {
            if let Some(dir) = &m.dirs[t] {
                row.racecar_gym[t] = transfers.of_run(dir, track).cloned();
            }
        }
    }
}

#[cfg(test)]
mod test;
