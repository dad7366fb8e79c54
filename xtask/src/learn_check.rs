//! `cargo xtask learn-check`: a short controlled `dreamer train` run that says whether the agent
//! learns, for iterating on the learning pipeline (not in CI: it takes about a quarter of an hour
//! on one core of the 2-core development machine).
//!
//! The run is counted in agent steps, not wall time, and runs on one thread by default, so that
//! it is the same run on every machine (same seed and thread count, same numbers; a different
//! thread count changes the last bits and so the run). It passes when the best evaluation
//! reaches `--pass` and the last one keeps at least `--hold` of it (no collapse afterwards).

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context};
use eval::EvalRecord;

use crate::ablate::exec::dreamer_bin;

/// Defaults, measured on the 2-core development machine (docs/dreamer.md, "learn-check").
const DEFAULT_TRACK: &str = "columbia";
/// Long enough for seed 0 of the `cpu` preset, which stands still on Columbia for 15k agent
/// steps before it laps at 25k (docs/dreamer.md); 15k could not tell it from a broken pipeline.
const DEFAULT_STEPS: u64 = 30_000;
/// One thread: the same run on a laptop and on a 64-core server.
const DEFAULT_THREADS: usize = 1;
const DEFAULT_PASS: f32 = 1.0;
const DEFAULT_HOLD: f32 = 0.6;

/// The flags of `cargo xtask learn-check`.
#[derive(clap::Args, Debug)]
pub struct LearnCheckFlags {
    /// A shipped track name or a path to a user map.
    #[arg(long, value_name = "NAME|PATH", default_value = DEFAULT_TRACK)]
    track: String,
    /// The start pose on a ROS map without one.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
    /// Agent steps of the run.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_STEPS)]
    steps: u64,
    /// The run's seed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// The config preset or TOML file.
    #[arg(long, value_name = "cpu|PATH", default_value = "cpu")]
    config: String,
    /// A config override, as in `dreamer train --set` (repeatable).
    #[arg(long, value_name = "K=V")]
    set: Vec<String>,
    /// The best evaluation progress (laps) that passes.
    #[arg(long, value_name = "P", default_value_t = DEFAULT_PASS)]
    pass: f32,
    /// The share of the best that the last evaluation must keep.
    #[arg(long, value_name = "F", default_value_t = DEFAULT_HOLD)]
    hold: f32,
    /// Threads of the run.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_THREADS)]
    threads: usize,
    /// The run directory [default: runs/learn-check-<track>-s<seed>].
    #[arg(long, value_name = "DIR")]
    out: Option<String>,
    /// Continue an interrupted learn-check in `--out` from its newest checkpoint, with the run's
    /// own config (`dreamer train --resume`; `--set` is refused, as there), then judge it.
    #[arg(long)]
    resume: bool,
}

/// Trains one short run and prints PASS or FAIL.
pub fn run(flags: &LearnCheckFlags) -> anyhow::Result<()> {
    let track = flags.track.clone();
    let (steps, seed, pass, hold) = (flags.steps, flags.seed, flags.pass, flags.hold);
    let threads = flags.threads;
    let config = flags.config.clone();
    let out = PathBuf::from(flags.out.clone().unwrap_or_else(|| {
        // A path names its run after the file: `maps/lab.yaml` -> `learn-check-lab-s0`.
        let stem = std::path::Path::new(&track)
            .file_stem()
            .map_or_else(|| track.clone(), |s| s.to_string_lossy().into_owned());
        format!("runs/learn-check-{stem}-s{seed}")
    }));
    let held = out.join("config.toml").exists();
    if held && !flags.resume {
        bail!(
            "{} already holds a run; remove it, pass another --out, or --resume it",
            out.display()
        );
    }
    if flags.resume && !held {
        bail!("--resume: {} holds no run to continue", out.display());
    }
    if flags.resume && !flags.set.is_empty() {
        bail!("--resume continues the run with its own config.toml; --set is refused");
    }
    let bin = dreamer_bin(true)?;
    let mut cmd = Command::new(&bin);
    cmd.args(["train", "--quiet", "--track", &track])
        .args(["--seed", &seed.to_string(), "--steps", &steps.to_string()])
        .args(["--threads", &threads.to_string()])
        .arg("--out")
        .arg(&out);
    if flags.resume {
        cmd.arg("--resume");
    } else {
        cmd.args(["--config", &config]);
    }
    if let Some(start) = &flags.start {
        cmd.args(["--start", start]);
    }
    for s in &flags.set {
        cmd.args(["--set", s]);
    }
    eprintln!(
        "learn-check: {config} on {track}, seed {seed}, {steps} agent steps -> {}",
        out.display()
    );
    let t0 = Instant::now();
    let status = cmd
        .status()
        .with_context(|| format!("running {}", bin.display()))?;
    if !status.success() {
        bail!("dreamer train failed ({status}); see {}", out.display());
    }
    let records = eval::read_jsonl::<EvalRecord>(&out.join("eval.jsonl"))?.records;
    let Some(last) = records.last() else {
        bail!("{} has no evaluation", out.join("eval.jsonl").display());
    };
    println!("agent steps   progress   mean speed (m/s)   collisions");
    for r in &records {
        let n = r.episodes.len().max(1) as f32;
        let speed = r.episodes.iter().map(|e| e.mean_speed).sum::<f32>() / n;
        let crashes = r.episodes.iter().filter(|e| e.collision).count();
        let bar = "#".repeat((r.progress.clamp(0.0, 2.0) * 20.0) as usize);
        println!(
            "{:>11}   {:>8.3}   {:>16.2}   {:>4}/{}   {bar}",
            r.step,
            r.progress,
            speed,
            crashes,
            r.episodes.len()
        );
    }
    let best = records
        .iter()
        .max_by(|a, b| a.progress.total_cmp(&b.progress))
        .expect("at least one record");
    let ok = best.progress >= pass && last.progress >= hold * best.progress;
    println!(
        "{}: peak {:.3} at {} agent steps (pass ≥ {pass}), last {:.3} (must hold ≥ {:.0} % of \
         the peak); {:.1} min",
        if ok { "PASS" } else { "FAIL" },
        best.progress,
        best.step,
        last.progress,
        hold * 100.0,
        t0.elapsed().as_secs_f64() / 60.0
    );
    if !ok {
        std::process::exit(1);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        flags: LearnCheckFlags,
    }

    fn flags(args: &[&str]) -> LearnCheckFlags {
        Wrap::parse_from(std::iter::once("learn-check").chain(args.iter().copied())).flags
    }

    #[test]
    fn resume_needs_a_run_and_takes_no_overrides() {
        let dir = std::env::temp_dir().join(format!("xtask-lc-resume-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.to_str().unwrap();
        let err = run(&flags(&["--out", out, "--resume"]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("holds no run to continue"), "{err}");
        std::fs::write(dir.join("config.toml"), "").unwrap();
        let err = run(&flags(&["--out", out])).unwrap_err().to_string();
        assert!(
            err.contains("already holds a run") && err.contains("--resume"),
            "{err}"
        );
        let err = run(&flags(&[
            "--out",
            out,
            "--resume",
            "--set",
            "train.steps=5",
        ]))
        .unwrap_err()
        .to_string();
        assert!(err.contains("--set is refused"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
