//! Running trials as `model-free train` processes, and the settings a search directory keeps.

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{bail, Context};
use eval::{CurvePoint, RunDir};
use serde::{Deserialize, Serialize};

use super::search::TrialRunner;
use super::space::Params;
use super::{Plan, Schedule};
use crate::ablate::exec::{workspace_bin, MODEL_FREE};

/// What `DIR/search.json` keeps: a rerun into the same directory with other settings would mix
/// incomparable trials, so it is refused.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct SearchMeta {
    algo: String,
    track: String,
    start: Option<String>,
    seed: u64,
    schedule: Schedule,
}

/// Compares `plan` with the directory's `search.json`, writing it (when `write`) on the first
/// search.
pub(super) fn check_meta(plan: &Plan, write: bool) -> anyhow::Result<()> {
    let meta = SearchMeta {
        algo: plan.algo.to_string(),
        track: plan.track.clone(),
        start: plan.start.clone(),
        seed: plan.seed,
        schedule: plan.schedule,
    };
    let path = plan.out.join("search.json");
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            let old: SearchMeta = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a search record", path.display()))?;
            if old != meta {
                bail!(
                    "{} holds a search with other settings ({old:?}; now {meta:?}): rerun it \
                     with the same flags (--trials and --startup may change), or pass another --out",
                    plan.out.display()
                );
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if write {
                std::fs::create_dir_all(&plan.out)
                    .with_context(|| format!("creating {}", plan.out.display()))?;
                std::fs::write(&path, serde_json::to_string_pretty(&meta)? + "\n")
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    }
    Ok(())
}

/// Trial `trial`'s run directory.
pub fn trial_dir(out: &Path, trial: usize) -> PathBuf {
    out.join(format!("trial-{trial:03}"))
}

/// The `model-free` arguments of one rung of `trial` (without the binary): the first rung sets
/// the schedule and the parameters, the others resume with the run's own config.
pub fn train_args(
    plan: &Plan,
    trial: usize,
    params: &Params,
    budget: u64,
    resume: bool,
) -> Vec<String> {
    let mut a: Vec<String> = ["train", "--config", plan.algo, "--track", &plan.track]
        .map(String::from)
        .to_vec();
    if let Some(start) = &plan.start {
        a.extend(["--start".to_string(), start.clone()]);
    }
    a.extend([
        "--seed".to_string(),
        plan.seed.to_string(),
        "--out".to_string(),
        trial_dir(&plan.out, trial).display().to_string(),
        "--steps".to_string(),
        budget.to_string(),
    ]);
    if resume {
        // A resumed run keeps its own config.toml: `model-free` refuses `--set` with `--resume`.
        a.push("--resume".to_string());
    } else {
        // The whole trial's length as `run.steps`, so that schedules (PPO's learning-rate
        // annealing) follow the trial, not the rung.
        let sets = [
            format!("run.steps={}", plan.schedule.steps),
            format!("run.checkpoint_every={}", plan.schedule.rung_steps()),
            format!("run.eval_every={}", plan.schedule.eval_every),
        ];
        let params = params.iter().map(|(k, v)| format!("{k}={v}"));
        for set in sets.into_iter().chain(params) {
            a.extend(["--set".to_string(), set]);
        }
    }
    a.push("--quiet".to_string());
    if let Some(n) = plan.threads {
        a.extend(["--threads".to_string(), n.to_string()]);
    }
    a
}

/// The last `lines` lines of the file at `path` (at most 4000 bytes), or a note why none.
fn tail(path: &Path, lines: usize) -> String {
    let Ok(text) = std::fs::read_to_string(path) else {
        return format!("({} unreadable)", path.display());
    };
    let all: Vec<&str> = text.lines().collect();
    let s = all[all.len().saturating_sub(lines)..].join("\n");
    let cut = s.len().saturating_sub(4000);
    s.char_indices()
        .find(|(i, _)| *i >= cut)
        .map_or(String::new(), |(i, _)| s[i..].to_string())
}

/// Runs each rung as a `model-free train` process, its stdout and stderr appended to
/// `<out>/logs/trial-NNN.{out,err}`.
pub(super) struct ProcessRunner<'a> {
    /// The search.
    pub(super) plan: &'a Plan,
    /// The binary; located (and built) on the first rung, so a finished search reports without
    /// building.
    pub(super) bin: Option<PathBuf>,
}

impl TrialRunner for ProcessRunner<'_> {
    fn run_rung(
        &mut self,
        trial: usize,
        params: &Params,
        budget: u64,
        resume: bool,
    ) -> anyhow::Result<Vec<CurvePoint>> {
        let bin = match &self.bin {
            Some(b) => b.clone(),
            None => self.bin.insert(workspace_bin(MODEL_FREE, true)?).clone(),
        };
        let dir = trial_dir(&self.plan.out, trial);
        // A trial recorded as started whose run never created its directory starts fresh. One
        // interrupted after a rung trained but before it was recorded resumes at that rung's
        // budget: `model-free` then trains nothing (or retrains from the newest checkpoint what
        // came after it) and the curve is read as usual.
        let resume = resume && dir.join(eval::run_dir::CONFIG).is_file();
        let logs = self.plan.out.join("logs");
        std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
        let open = |ext: &str| {
            let path = logs.join(format!("trial-{trial:03}.{ext}"));
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .with_context(|| format!("opening {}", path.display()))
                .map(|f| (f, path))
        };
        let ((out, _), (err, err_path)) = (open("out")?, open("err")?);
        let status = Command::new(&bin)
            .args(train_args(self.plan, trial, params, budget, resume))
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .status()
            .with_context(|| format!("starting {}", bin.display()))?;
        if !status.success() {
            bail!(
                "{} train exited with {status}; the tail of {}:\n{}",
                bin.display(),
                err_path.display(),
                tail(&err_path, 20)
            );
        }
        Ok(RunDir::open(&dir)?.eval_curve()?)
    }
}
