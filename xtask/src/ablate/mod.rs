//! `cargo xtask ablate`: the paper's ablation sweep (Figures 4-6), input x cell x divergence x
//! track x seed, each run a `dreamer train` process, and a report of the figures as tables and
//! plots.
//!
//! The flags are [`AblateFlags`]; `--demo` trains nothing (see `demo`).
//!
//! Resumable: a run whose directory has `done` is skipped, one whose directory exists without it
//! is continued with `--resume`, the others start fresh.

mod claims;
mod demo;
pub(crate) mod exec;
mod flags;
pub(crate) mod grid;
pub(crate) mod metrics;
pub(crate) mod report;
mod slurm;
pub(crate) mod summary;

use std::path::Path;
use std::time::Duration;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

pub use flags::{AblateFlags, Executor};

use exec::{state, Job, Settings, State};
use grid::{grid, Filter, Run};
use summary::Summary;

/// Per-configuration defaults for `--dry-run`'s wall-time estimate where the output directory has
/// no finished run to measure: `(config, env steps/s of one run, training budget in env steps)`.
///
/// Measured on the 2-core development VM (2 threads, other jobs running, so upper bounds on the
/// time): `cpu` (polarbarchart + LS3C + DCD on Austria, `train.steps = 60_000`) ran at about 12
/// agent steps/s over a whole run, prefill included (docs/dreamer.md); `paper` takes about 17.5 s
/// per update with 100 updates per 1000 agent steps, about 0.57 agent steps/s, for its 5M steps.
/// Once a sweep has finished runs, their own `step / wall_s` is used instead.
pub const DEFAULT_ESTIMATES: [(&str, f64, u64); 2] =
    [("cpu", 12.0, 60_000), ("paper", 0.57, 5_000_000)];

/// What the output directory's runs were made with, kept in `<out>/ablate.json`: a second sweep
/// into the same directory with another configuration or budget would mix incomparable runs (and
/// skip "done" runs that are not), so it is refused.
#[derive(Serialize, Deserialize, PartialEq, Debug)]
struct SweepMeta {
    config_text: String,
    budget: Option<u64>,
}

/// A `--tracks` entry as a grid track: a shipped name stays a name; a user map is loaded once
/// here (so a broken map fails before any run starts), named after its file, and passed to the
/// runs as an absolute path (they may run in other directories, on other nodes).
fn grid_track(spec: &str, start: Option<&str>, cwd: &Path) -> anyhow::Result<grid::GridTrack> {
    use racing_sim::track::{parse_pose, TrackSource};
    let pose = start.map(parse_pose).transpose()?;
    let source = TrackSource::identify_in(cwd, spec, pose)?;
    let Some(path) = source.path() else {
        return Ok(grid::GridTrack::shipped(spec));
    };
    let arg = path.display().to_string();
    let track = source.load()?;
    Ok(grid::GridTrack {
        name: track.name,
        arg,
        start: start.map(str::to_string),
    })
}

/// Runs the sweep (or its report, plan or demo) that `flags` ask for.
pub fn run(flags: &AblateFlags) -> anyhow::Result<()> {
    run_in(flags, &std::env::current_dir()?, None)
}

/// [`run_in`] with the flags parsed from `args`, the words after `ablate`.
#[cfg(test)]
fn run_with(args: &[String], cwd: &Path, bin: Option<&Path>) -> anyhow::Result<()> {
    run_in(&crate::cli::parse_flags("ablate", args)?, cwd, bin)
}

/// [`run`] with relative paths resolved against `cwd`, and `bin` (when given) in place of the
/// located `dreamer` binary: the tests' fake, without touching the process-wide environment.
fn run_in(flags: &AblateFlags, cwd: &Path, bin: Option<&Path>) -> anyhow::Result<()> {
    let locate = |build| match bin {
        Some(b) => Ok(b.to_path_buf()),
        None => exec::dreamer_bin(build),
    };
    let seeds = flags.seeds;
    let jobs_n = flags.jobs.max(1);
    let budget = flags.budget;
    let start = flags.start.as_deref();
    let tracks = match &flags.tracks {
        None if start.is_some() => {
            bail!(
                "--start needs --tracks (a ROS map); the paper's tracks have their own start lines"
            )
        }
        None => grid::paper_tracks(),
        Some(list) => list
            .split(',')
            .map(|spec| grid_track(spec.trim(), start, cwd))
            .collect::<anyhow::Result<_>>()?,
    };
    let filter = Filter::parse_on(flags.only.as_deref().unwrap_or(""), &tracks)?;
    let dry_run = flags.dry_run;
    let out = cwd.join(&flags.out);
    let config_name = flags.config.as_str();
    let config = match config_name {
        "cpu" | "paper" => cwd.join(format!("experiments/configs/{config_name}.toml")),
        path => cwd.join(path),
    };
    let executor = flags.executor;

    let runs: Vec<Run> = grid::grid_on(&tracks, seeds)
        .into_iter()
        .filter(|r| filter.accepts(r))
        .collect();
    if runs.is_empty() {
        bail!("--only selects no run");
    }
    if flags.report {
        return write_report(&out, &runs, config_name, budget);
    }
    if flags.demo {
        let budget = budget.unwrap_or(demo::DEFAULT_BUDGET);
        demo::write_runs(&out, &runs, budget)?;
        return write_report(&out, &runs, "none (--demo: made-up runs)", Some(budget));
    }
    let config_text = match std::fs::read_to_string(&config) {
        Ok(t) => Some(t),
        Err(_) if dry_run => None,
        Err(e) => bail!(
            "--config {config_name}: cannot read {}: {e}",
            config.display()
        ),
    };
    if let Some(text) = &config_text {
        check_meta(&out, text, budget, dry_run)?;
    }
    let jobs: Vec<Job> = runs
        .iter()
        .filter_map(|run| {
            let dir = out.join(run.name());
            match state(&dir) {
                State::Done => None,
                s => Some(Job {
                    run: run.clone(),
                    dir,
                    resume: s == State::Interrupted,
                }),
            }
        })
        .collect();

    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let defaults = slurm::Resources::default();
    let res = slurm::Resources {
        cpus: flags.slurm_cpus.unwrap_or(defaults.cpus),
        mem: flags.slurm_mem.clone().unwrap_or(defaults.mem),
        time: flags.slurm_time.clone().unwrap_or(defaults.time),
        partition: flags.slurm_partition.clone(),
    };
    let threads = match executor {
        Executor::Slurm => res.cpus,
        Executor::Local => flags.threads.unwrap_or((cores / jobs_n).max(1)),
    };

    if dry_run {
        print_plan(&out, &runs, &jobs, config_name, budget, jobs_n);
        if executor == Executor::Slurm && !jobs.is_empty() {
            let settings = Settings {
                bin: locate(false)?,
                config,
                budget,
                threads,
                grid_keys: true,
            };
            print!("{}", slurm::script(&jobs, &settings, &res, &out));
        }
        return Ok(());
    }
    if jobs.is_empty() {
        eprintln!("all {} selected runs are done", runs.len());
        return write_report(&out, &runs, config_name, budget);
    }
    let settings = Settings {
        bin: locate(true)?,
        config,
        budget,
        threads,
        grid_keys: true,
    };
    let mut failed = Vec::new();
    if executor == Executor::Local {
        eprintln!(
            "{} runs on {jobs_n} workers, {threads} threads each",
            jobs.len()
        );
        for o in exec::run_local(&jobs, &settings, &out, jobs_n) {
            if let Err(e) = o.result {
                failed.push(format!("{}: {e} (log: {})", o.name, o.log.display()));
            }
        }
    } else {
        std::fs::create_dir_all(out.join("logs"))?;
        let path = out.join("ablate.sbatch");
        std::fs::write(&path, slurm::script(&jobs, &settings, &res, &out))?;
        let id = slurm::submit(&path)?;
        eprintln!(
            "submitted {} as slurm job {id} ({} array tasks)",
            path.display(),
            jobs.len()
        );
        if flags.no_wait {
            eprintln!("not waiting; once it is finished: cargo xtask ablate --report (same flags)");
            return Ok(());
        }
        let poll = Duration::from_secs_f64(flags.slurm_poll);
        slurm::wait(&id, &jobs, poll)?;
        for j in jobs.iter().filter(|j| state(&j.dir) != State::Done) {
            failed.push(format!(
                "{}: no done marker after the slurm job (logs: {}, {}/slurm-{id}_*.out)",
                j.run.name(),
                j.dir.join("log.txt").display(),
                out.join("logs").display()
            ));
        }
    }
    write_report(&out, &runs, config_name, budget)?;
    if !failed.is_empty() {
        bail!(
            "{} of {} runs failed:\n  {}",
            failed.len(),
            jobs.len(),
            failed.join("\n  ")
        );
    }
    Ok(())
}

/// Refuses an output directory made with another configuration or budget; records them in a new
/// one (not on a dry run, which writes nothing).
fn check_meta(
    out: &Path,
    config_text: &str,
    budget: Option<u64>,
    dry_run: bool,
) -> anyhow::Result<()> {
    let path = out.join("ablate.json");
    let meta = SweepMeta {
        config_text: config_text.to_string(),
        budget,
    };
    if let Ok(text) = std::fs::read_to_string(&path) {
        let old: SweepMeta =
            serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
        if old != meta {
            bail!(
                "{} holds runs made with another configuration or --budget (see {}); use another --out",
                out.display(),
                path.display()
            );
        }
    } else if !dry_run {
        std::fs::create_dir_all(out)?;
        std::fs::write(&path, serde_json::to_string_pretty(&meta)?)?;
    }
    Ok(())
}

/// Env steps/s of one run, measured over the finished runs in `out` (total steps over total wall
/// time of their last metrics lines), and how many runs that is.
fn measured_speed(out: &Path) -> Option<(f64, usize)> {
    let (mut steps, mut wall, mut n) = (0.0, 0.0, 0);
    for run in grid(64) {
        let dir = out.join(run.name());
        if state(&dir) != State::Done {
            continue;
        }
        if let Some((s, w)) = Summary::read(&run, &dir).last.filter(|&(_, w)| w > 0.0) {
            steps += s as f64;
            wall += w;
            n += 1;
        }
    }
    (n > 0).then(|| (steps / wall, n))
}

fn print_plan(
    out: &Path,
    runs: &[Run],
    jobs: &[Job],
    config: &str,
    budget: Option<u64>,
    workers: usize,
) {
    for r in runs {
        let dir = out.join(r.name());
        let action = match state(&dir) {
            State::Done => "skip (done)",
            State::Interrupted => "resume",
            State::New => "start",
        };
        println!("{:<42} {action}", r.name());
    }
    if jobs.is_empty() {
        println!(
            "\nall {} selected runs are done: nothing to run",
            runs.len()
        );
        return;
    }
    let default = DEFAULT_ESTIMATES.iter().find(|e| e.0 == config);
    let Some(budget) = budget.or(default.map(|e| e.2)) else {
        println!(
            "\n{} to run; no --budget and no default budget for config {config}: no estimate",
            jobs.len()
        );
        return;
    };
    let (speed, source) = match (measured_speed(out), default) {
        (Some((v, n)), _) => (
            v,
            format!("measured over {n} finished runs in {}", out.display()),
        ),
        (None, Some(e)) => (
            e.1,
            format!("DEFAULT_ESTIMATES for `{config}` (an estimate, not a measurement)"),
        ),
        (None, None) => {
            println!(
                "\n{} to run; no finished run to measure and no default for config {config}",
                jobs.len()
            );
            return;
        }
    };
    let remaining: f64 = jobs
        .iter()
        .map(|j| {
            let done = Summary::read(&j.run, &j.dir).last.map_or(0, |l| l.0);
            budget.saturating_sub(done) as f64
        })
        .sum();
    let wall = remaining / speed / workers.min(jobs.len()).max(1) as f64;
    println!(
        "\n{} of {} runs to run, {remaining:.0} env steps; at {speed:.1} env steps/s per run ({source}) \
         on {workers} workers: about {:.1} h",
        jobs.len(),
        runs.len(),
        wall / 3600.0
    );
}

fn write_report(out: &Path, runs: &[Run], config: &str, budget: Option<u64>) -> anyhow::Result<()> {
    let summaries: Vec<Summary> = runs
        .iter()
        .map(|r| Summary::read(r, &out.join(r.name())))
        .collect();
    let notes = format!(
        "Configuration `{config}`, budget {}, {} selected runs, run directories under `{}`.\n",
        budget.map_or("from the configuration".to_string(), |b| format!(
            "{b} env steps"
        )),
        runs.len(),
        out.display()
    );
    let path = report::write(out, &summaries, &notes)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod report_test;
#[cfg(test)]
mod test;
