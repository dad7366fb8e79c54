//! Running the sweep's runs: their state on disk, the `dreamer` command line of each, locating
//! the workspace binaries xtask runs (`dreamer`, `model-free`), and the local process pool.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context};

use super::grid::Run;

/// Where a run stands on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Its directory has the `done` marker: skipped.
    Done,
    /// Its directory exists without `done`: an interrupted run, continued with `--resume`.
    Interrupted,
    /// No directory yet: started fresh.
    New,
}

/// The state of the run whose directory is `dir`.
pub fn state(dir: &Path) -> State {
    if dir.join("done").exists() {
        State::Done
    } else if dir.exists() {
        State::Interrupted
    } else {
        State::New
    }
}

/// One run to execute.
#[derive(Clone, Debug)]
pub struct Job {
    /// The grid point.
    pub run: Run,
    /// Its run directory.
    pub dir: PathBuf,
    /// Whether it continues an interrupted run.
    pub resume: bool,
}

/// What every run of one sweep shares.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The `dreamer` binary.
    pub bin: PathBuf,
    /// The training configuration file.
    pub config: PathBuf,
    /// `--steps`, the training budget; `None` leaves the configuration's.
    pub budget: Option<u64>,
    /// `--threads` of each run.
    pub threads: usize,
    /// Whether each run's grid point goes to the binary as `--set` keys (`model.obs`,
    /// `rssm.cell`, `rssm.divergence`): true for `dreamer`; the `model-free` binary has none of
    /// those keys, its configuration is the preset alone.
    pub grid_keys: bool,
}

/// The arguments of `dreamer` (or `model-free`, which takes the same ones) for `job`, without
/// the binary itself.
pub fn args(job: &Job, s: &Settings) -> Vec<String> {
    let mut a = vec![
        "train".to_string(),
        "--config".to_string(),
        s.config.display().to_string(),
        "--track".to_string(),
        job.run.track_arg.clone(),
        "--seed".to_string(),
        job.run.seed.to_string(),
        "--out".to_string(),
        job.dir.display().to_string(),
    ];
    if let Some(start) = &job.run.track_start {
        a.extend(["--start".to_string(), start.clone()]);
    }
    if let Some(steps) = s.budget {
        a.extend(["--steps".to_string(), steps.to_string()]);
    }
    // A resumed run keeps its own config.toml, which holds its grid point: `dreamer` refuses
    // `--set` with `--resume`.
    if s.grid_keys && !job.resume {
        for set in job.run.sets() {
            a.extend(["--set".to_string(), set]);
        }
    }
    a.extend(["--threads".to_string(), s.threads.to_string()]);
    if job.resume {
        a.push("--resume".to_string());
    }
    a
}

/// Where a run's output goes while it runs: `dreamer` refuses an existing run directory without
/// `--resume`, so the log cannot be created inside it before the run starts. It is appended to
/// `<run_dir>/log.txt` once the run exits ([`keep_log`]).
pub fn live_log(out: &Path, run: &Run) -> PathBuf {
    out.join("logs").join(format!("{}.log", run.name()))
}

/// Appends the live log to `<run_dir>/log.txt` and removes it; leaves it where it is when the run
/// never created its directory (it failed before), so the error stays readable.
pub fn keep_log(live: &Path, dir: &Path) -> std::io::Result<PathBuf> {
    if !dir.is_dir() {
        return Ok(live.to_path_buf());
    }
    let kept = dir.join("log.txt");
    let mut from = File::open(live)?;
    let mut to = OpenOptions::new().create(true).append(true).open(&kept)?;
    std::io::copy(&mut from, &mut to)?;
    std::fs::remove_file(live)?;
    Ok(kept)
}

/// A release binary of the workspace that xtask runs as a process (it never links the crate, so
/// a crate being rewritten cannot break xtask's build).
#[derive(Clone, Copy, Debug)]
pub struct WorkspaceBin {
    /// The package that builds it.
    pub package: &'static str,
    /// The binary's name.
    pub bin: &'static str,
    /// The environment variable that points at a prebuilt one instead.
    pub env: &'static str,
}

/// The `dreamer` training binary.
pub const DREAMER: WorkspaceBin = WorkspaceBin {
    package: "dreamer-agent",
    bin: "dreamer",
    env: "DREAMER_BIN",
};

/// The `model-free` training binary (PPO, SAC, D4PG, MPO).
pub const MODEL_FREE: WorkspaceBin = WorkspaceBin {
    package: "model-free",
    bin: "model-free",
    env: "MODEL_FREE_BIN",
};

/// The `dreamer` binary; see [`workspace_bin`].
pub fn dreamer_bin(build: bool) -> anyhow::Result<PathBuf> {
    workspace_bin(DREAMER, build)
}

/// The binary `b`: `$<b.env>`, else `<target>/release/<b.bin>` beside this xtask's target
/// directory, brought up to date with `cargo build` when `build` is set (a no-op when it is
/// current; a stale binary would run old code).
pub fn workspace_bin(b: WorkspaceBin, build: bool) -> anyhow::Result<PathBuf> {
    if let Some(bin) = std::env::var_os(b.env) {
        let bin = PathBuf::from(bin);
        if !bin.is_file() {
            bail!("{}={} is not a file", b.env, bin.display());
        }
        return Ok(bin);
    }
    // xtask runs as `<target>/<profile>/xtask`.
    let exe = std::env::current_exe().context("locating the xtask executable")?;
    let target = exe
        .parent()
        .and_then(Path::parent)
        .context("the xtask executable has no target directory")?;
    let bin = target.join("release").join(b.bin);
    if !build {
        return Ok(bin);
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "-p", b.package, "--bin", b.bin])
        .env("CARGO_TARGET_DIR", target)
        .status()
        .with_context(|| format!("running cargo build for the {} binary", b.bin))?;
    if !status.success() || !bin.is_file() {
        bail!(
            "no {} binary at {} and `cargo build --release -p {} --bin {}` failed ({status}); \
             build it, or point {} at one",
            b.bin,
            bin.display(),
            b.package,
            b.bin,
            b.env
        );
    }
    Ok(bin)
}

/// How one run ended.
#[derive(Debug)]
pub struct Outcome {
    /// The run's directory name.
    pub name: String,
    /// `Ok` when the binary exited 0 and wrote `done`; otherwise why not.
    pub result: Result<(), String>,
    /// Wall time of the process, seconds.
    pub wall_s: f64,
    /// Where its output is.
    pub log: PathBuf,
}

/// Runs one job to completion, its output to its log.
fn run_one(job: &Job, s: &Settings, out: &Path) -> Outcome {
    let live = live_log(out, &job.run);
    let start = Instant::now();
    let result = (|| -> anyhow::Result<()> {
        std::fs::create_dir_all(live.parent().expect("logs/ has a parent"))?;
        let log = File::create(&live).with_context(|| format!("creating {}", live.display()))?;
        let status = Command::new(&s.bin)
            .args(args(job, s))
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .status()
            .with_context(|| format!("starting {}", s.bin.display()))?;
        if !status.success() {
            bail!("{status}");
        }
        if state(&job.dir) != State::Done {
            bail!("exited 0 without writing {}/done", job.dir.display());
        }
        Ok(())
    })();
    let log = keep_log(&live, &job.dir).unwrap_or(live);
    Outcome {
        name: job.run.name(),
        result: result.map_err(|e| format!("{e:#}")),
        wall_s: start.elapsed().as_secs_f64(),
        log,
    }
}

/// Runs `jobs` on `workers` threads, each driving one `dreamer` process at a time. A failing run
/// is reported and does not stop the others; outcomes come back in `jobs` order.
pub fn run_local(jobs: &[Job], s: &Settings, out: &Path, workers: usize) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let outcomes = Mutex::new(Vec::new());
    let (next, finished, outcomes_ref) = (&next, &finished, &outcomes);
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, jobs.len().max(1)) {
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(i) else { break };
                let o = run_one(job, s, out);
                let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
                match &o.result {
                    Ok(()) => {
                        eprintln!("[{k}/{}] {} done in {:.1} s", jobs.len(), o.name, o.wall_s)
                    }
                    Err(e) => eprintln!(
                        "[{k}/{}] {} FAILED after {:.1} s: {e} (log: {})",
                        jobs.len(),
                        o.name,
                        o.wall_s,
                        o.log.display()
                    ),
                }
                outcomes_ref
                    .lock()
                    .expect("no worker panicked")
                    .push((i, o));
            });
        }
    });
    let mut outcomes = outcomes.into_inner().expect("no worker panicked");
    outcomes.sort_by_key(|(i, _)| *i);
    outcomes.into_iter().map(|(_, o)| o).collect()
}
