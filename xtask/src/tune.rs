//! `cargo xtask tune ALGO --track T --trials N`: hyperparameter search for the model-free
//! baselines (PPO, SAC, D4PG, MPO), as the paper tuned its baselines with Optuna: seeded random
//! search over [`space::SPACES`] with median pruning at rungs, each trial a `model-free train` run.
//!
//! The flags are [`TuneFlags`].
//!
//! A trial trains in `K` rungs of `TOTAL / K` agent steps: `train --steps TOTAL/K`, then
//! `train --resume --steps 2·TOTAL/K`, and so on. The first rung sets `run.steps = TOTAL` (the
//! schedules follow the whole trial), `run.checkpoint_every = TOTAL/K`, `run.eval_every =
//! TOTAL/(K·E)` and the trial's parameters; the resumed rungs keep the run's config. So each rung
//! ends on a checkpoint and an evaluation. A trial's value at a rung is its best evaluation
//! progress so far; it is pruned when that is below the median of the values at the same rung of
//! the trials that completed or were pruned, once at least `M` of them reported that rung.
//!
//! `DIR/trials.jsonl` gets one line per trial state change ([`TrialRecord`]; the last line of a
//! trial is its state), `DIR/search.json` what the search was started with, `DIR/trial-NNN/` the
//! runs, `DIR/logs/` their output, `DIR/best.toml` the best complete trial's parameters.
//! Rerunning the same command skips finished trials and continues an interrupted one with
//! `--resume`; trial `i`'s parameters depend only on `(seed, i)`, so nothing is resampled.

mod process;
mod report;
mod search;
mod space;
#[cfg(test)]
mod test;

use std::path::PathBuf;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use crate::ablate::exec::{workspace_bin, MODEL_FREE};
use process::{check_meta, ProcessRunner};
use report::{dry_run, report};
use search::search;
use space::{space, Param};

/// The rungs of every trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Schedule {
    /// Agent steps of a whole trial.
    pub steps: u64,
    /// Rungs per trial.
    pub rungs: usize,
    /// Agent steps between evaluations (divides a rung).
    pub eval_every: u64,
}

impl Schedule {
    /// `steps` in `rungs` equal rungs with `evals_per_rung` evaluations each, or why not.
    pub fn new(steps: u64, rungs: usize, evals_per_rung: u64) -> anyhow::Result<Self> {
        if rungs == 0 {
            bail!("--rungs must be at least 1");
        }
        if evals_per_rung == 0 {
            bail!("--evals-per-rung must be at least 1");
        }
        if steps == 0 || !steps.is_multiple_of(rungs as u64) {
            bail!(
                "--steps {steps} is not a positive multiple of --rungs {rungs}: every rung must \
                 be as long and end on a checkpoint"
            );
        }
        let rung = steps / rungs as u64;
        if !rung.is_multiple_of(evals_per_rung) {
            bail!(
                "a rung of {rung} agent steps is not divisible by --evals-per-rung \
                 {evals_per_rung}: every rung must end on an evaluation"
            );
        }
        Ok(Self {
            steps,
            rungs,
            eval_every: rung / evals_per_rung,
        })
    }

    /// Agent steps per rung.
    pub fn rung_steps(&self) -> u64 {
        self.steps / self.rungs as u64
    }

    /// The `--steps` budget at the end of rung `rung` (from 0).
    pub fn budget(&self, rung: usize) -> u64 {
        (rung as u64 + 1) * self.rung_steps()
    }
}

/// One search, resolved from the command line.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The algorithm, also its `--config` preset.
    pub algo: &'static str,
    /// Its search space.
    pub space: &'static [Param],
    /// `--track` as given to the runs.
    pub track: String,
    /// `--start`, for a ROS map.
    pub start: Option<String>,
    /// The sampler's seed and every trial's training seed (the trials differ in their
    /// parameters only).
    pub seed: u64,
    /// Trials to run.
    pub trials: usize,
    /// Reports a rung needs before it prunes.
    pub startup: usize,
    /// The rungs.
    pub schedule: Schedule,
    /// `--threads` of the runs, if given.
    pub threads: Option<usize>,
    /// The output directory.
    pub out: PathBuf,
}

/// The command line, before the track and the preset are looked at.
struct Options {
    algo: &'static str,
    space: &'static [Param],
    track: String,
    start: Option<String>,
    trials: usize,
    steps: Option<u64>,
    rungs: usize,
    evals_per_rung: u64,
    seed: u64,
    startup: usize,
    out: Option<PathBuf>,
    bin: Option<PathBuf>,
    threads: Option<usize>,
    dry_run: bool,
}

/// The flags of `cargo xtask tune`.
#[derive(clap::Args, Debug)]
pub struct TuneFlags {
    /// The model-free algorithm whose hyperparameters are searched.
    #[arg(value_name = "ppo|sac|d4pg|mpo")]
    algo: String,
    /// A shipped track name or a path to a user map.
    #[arg(long, value_name = "NAME|PATH")]
    track: String,
    /// The start pose on a ROS map without one.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
    /// Trials to run (at least 1).
    #[arg(long, value_name = "N")]
    trials: usize,
    /// Agent steps per trial [default: the preset's `run.steps`, so required while the presets
    /// leave it to the crate's default].
    #[arg(long, value_name = "TOTAL")]
    steps: Option<u64>,
    /// Rungs per trial.
    #[arg(long, value_name = "K", default_value_t = 4)]
    rungs: usize,
    /// Evaluations per rung.
    #[arg(long, value_name = "E", default_value_t = 2)]
    evals_per_rung: u64,
    /// The sampler's seed and every trial's training seed.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Trials that must report a rung before it prunes.
    #[arg(long, value_name = "M", default_value_t = 3)]
    startup: usize,
    /// The search's directory [default: experiments/tune/<algo>-<track>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The `model-free` binary [default: $MODEL_FREE_BIN, else target/release/model-free, built
    /// first].
    #[arg(long, value_name = "PATH")]
    bin: Option<PathBuf>,
    /// Threads of each run (passed to it).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Print the trials and their commands; run and write nothing.
    #[arg(long)]
    dry_run: bool,
}

/// [`options`] of the flags parsed from `args`, the words after `tune`.
#[cfg(test)]
fn parse(args: &[String]) -> anyhow::Result<Options> {
    options(crate::cli::parse_flags("tune", args)?)
}

/// The flags checked: a known algorithm, and counts that can run.
fn options(flags: TuneFlags) -> anyhow::Result<Options> {
    let (algo, space) = space(&flags.algo)?;
    if flags.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if flags.rungs == 0 {
        bail!("--rungs must be at least 1");
    }
    if flags.startup == 0 {
        bail!("--startup must be at least 1 (the median of no trials prunes nothing)");
    }
    Ok(Options {
        algo,
        space,
        track: flags.track,
        start: flags.start,
        trials: flags.trials,
        steps: flags.steps,
        rungs: flags.rungs,
        evals_per_rung: flags.evals_per_rung,
        seed: flags.seed,
        startup: flags.startup,
        out: flags.out,
        bin: flags.bin,
        threads: flags.threads,
        dry_run: flags.dry_run,
    })
}

/// `run.steps` of the preset `experiments/configs/model-free/<algo>.toml`.
fn preset_steps(algo: &str) -> anyhow::Result<u64> {
    let path = PathBuf::from(format!("experiments/configs/model-free/{algo}.toml"));
    let no = |why: String| anyhow::anyhow!("{why}; pass --steps TOTAL");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| no(format!("reading {}: {e}", path.display())))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e| no(format!("{}: {e}", path.display())))?;
    table
        .get("run")
        .and_then(|r| r.get("steps"))
        .and_then(toml::Value::as_integer)
        .and_then(|s| u64::try_from(s).ok())
        .ok_or_else(|| no(format!("{} has no [run] steps", path.display())))
}

/// Runs (or with `--dry-run` prints) the search.
pub fn run(flags: TuneFlags) -> anyhow::Result<()> {
    let o = options(flags)?;
    let steps = match o.steps {
        Some(s) => s,
        None => preset_steps(o.algo)?,
    };
    let schedule = Schedule::new(steps, o.rungs, o.evals_per_rung)?;
    // Loading the track here makes a broken map fail before any trial, and names the directory.
    let track = crate::cli::load_track(&o.track, o.start.as_deref())?;
    let out = o
        .out
        .unwrap_or_else(|| PathBuf::from(format!("experiments/tune/{}-{}", o.algo, track.name)));
    let plan = Plan {
        algo: o.algo,
        space: o.space,
        track: o.track,
        start: o.start,
        seed: o.seed,
        trials: o.trials,
        startup: o.startup,
        schedule,
        threads: o.threads,
        out,
    };
    check_meta(&plan, !o.dry_run)?;
    if o.dry_run {
        let bin = match o.bin {
            Some(b) => b,
            None => workspace_bin(MODEL_FREE, false)?,
        };
        print!("{}", dry_run(&plan, &bin)?);
        return Ok(());
    }
    let mut runner = ProcessRunner {
        plan: &plan,
        bin: o.bin,
    };
    let records = search(&plan, &mut runner)?;
    let (table, best) = report(&plan, &records);
    print!("{table}");
    let Some(best) = best else {
        bail!(
            "no trial completed every rung; see {}",
            plan.out.join("trials.jsonl").display()
        );
    };
    let path = plan.out.join("best.toml");
    std::fs::write(&path, &best).with_context(|| format!("writing {}", path.display()))?;
    println!("\n{best}");
    eprintln!("wrote {}", path.display());
    Ok(())
}
