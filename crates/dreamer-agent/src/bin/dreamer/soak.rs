//! `dreamer soak`: crash safety, proven. A small training run is killed with SIGKILL at random
//! moments, every other one timed to land inside a checkpoint write (the weights, the replay,
//! the state), and resumed after each kill; at the end its logs and final checkpoint are
//! compared with an uninterrupted run of the same seed.
//!
//! The report counts the kills delivered (and how many hit a checkpoint write), the checkpoints
//! that resume had to reject as corrupt, the replay steps lost, and whether the metrics, the
//! evaluations and the final checkpoint are identical. Wall-clock fields (`wall_s`, `fps`,
//! `time`) differ between any two runs and are left out of the comparison.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{bail, Context, Result};
use clap::Args;
use dreamer_agent::replay::Replay;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::Value;

/// Options of `dreamer soak`.
#[derive(Args)]
pub struct SoakArgs {
    /// Folder for the two runs (`reference/`, `killed/`) and `soak.json`; must not exist.
    #[arg(long)]
    out: PathBuf,
    /// SIGKILLs to deliver.
    #[arg(long, default_value_t = 20)]
    kills: u32,
    /// Seed of the runs and of the kill moments.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Preset or TOML file of the runs.
    #[arg(long, default_value = "debug")]
    config: String,
    /// Track of the runs.
    #[arg(long, default_value = "austria")]
    track: String,
    /// Agent steps of each run.
    #[arg(long, default_value_t = 3000)]
    steps: u64,
    /// Config overrides for both runs (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

/// What the soak found, written to `soak.json`.
#[derive(Serialize)]
struct Report {
    kills: u32,
    kills_in_checkpoint_writes: u32,
    lives: u32,
    corrupted_checkpoints: usize,
    replay_steps_reference: u64,
    replay_steps_killed: u64,
    replay_steps_lost: i64,
    metrics_identical: bool,
    evaluations_identical: bool,
    final_checkpoint_identical: bool,
    reference_wall_s: f64,
    killed_wall_s: f64,
    provenance: eval::Provenance,
}

impl Report {
    fn passed(&self) -> bool {
        self.corrupted_checkpoints == 0
            && self.replay_steps_lost == 0
            && self.metrics_identical
            && self.evaluations_identical
            && self.final_checkpoint_identical
    }
}

/// Runs the soak; fails when any comparison differs.
pub fn soak(a: SoakArgs) -> Result<()> {
    if a.out.exists() {
        bail!(
            "{} exists; soak writes two fresh runs there",
            a.out.display()
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let exe = std::env::current_exe().context("locating the dreamer binary")?;
    let reference = a.out.join("reference");
    let killed = a.out.join("killed");
    let log = |name: &str| a.out.join(format!("{name}.log"));

    let t0 = Instant::now();
    let status = train(&exe, &a, &reference, false, &log("reference"))?.wait()?;
    if !status.success() {
        bail!(
            "the reference run failed ({status}); see {}",
            log("reference").display()
        );
    }
    let reference_wall_s = t0.elapsed().as_secs_f64();
    eprintln!(
        "soak: reference run {reference_wall_s:.1} s; now {} kills",
        a.kills
    );

    let mut rng = ChaCha8Rng::seed_from_u64(a.seed ^ 0x50a4);
    let (mut kills, mut in_writes, mut lives) = (0u32, 0u32, 0u32);
    // A kill lands on average every 1.5 / kills of the reference's time after a start, so the
    // kills spread over the whole run (each life also pays its start-up).
    let horizon = Duration::from_secs_f64(reference_wall_s * 3.0 / f64::from(a.kills.max(1)));
    let t1 = Instant::now();
    loop {
        let resume = killed.join("config.toml").exists();
        let mut child = train(&exe, &a, &killed, resume, &log("killed"))?;
        lives += 1;
        if kills < a.kills {
            // Odd kills hunt for a checkpoint write (for up to three horizons), even ones fall
            // at a random moment.
            let at_write = kills % 2 == 1;
            let deadline = Instant::now()
                + if at_write {
                    horizon * 3
                } else {
                    horizon.mul_f64(rng.random_range(0.02..1.0))
                };
            let born = Instant::now();
            if let Some(hit_write) = kill_at(&mut child, &killed, at_write, deadline, &mut rng)? {
                kills += 1;
                in_writes += u32::from(hit_write);
                eprintln!(
                    "soak: kill {kills} after {:.3} s of life {lives}{}",
                    born.elapsed().as_secs_f64(),
                    if hit_write {
                        ", inside a checkpoint write"
                    } else {
                        ""
                    }
                );
                continue;
            } // else it finished first
        }
        let status = child.wait()?;
        if !status.success() {
            bail!(
                "a resumed life failed ({status}); see {}",
                log("killed").display()
            );
        }
        break;
    }
    let killed_wall_s = t1.elapsed().as_secs_f64();

    let logs = std::fs::read_to_string(log("killed")).unwrap_or_default();
    let rejected = logs.matches("warning: not resuming from").count();
    let (steps_ref, steps_killed) = (
        final_replay_steps(&reference)?,
        final_replay_steps(&killed)?,
    );
    let report = Report {
        kills,
        kills_in_checkpoint_writes: in_writes,
        lives,
        corrupted_checkpoints: rejected,
        replay_steps_reference: steps_ref,
        replay_steps_killed: steps_killed,
        replay_steps_lost: steps_ref as i64 - steps_killed as i64,
        metrics_identical: jsonl_without_clocks(&reference.join("metrics.jsonl"))?
            == jsonl_without_clocks(&killed.join("metrics.jsonl"))?,
        evaluations_identical: same_evaluations(&reference, &killed)?,
        final_checkpoint_identical: same_final_checkpoint(&reference, &killed)?,
        reference_wall_s,
        killed_wall_s,
        provenance: eval::Provenance::capture(),
    };
    let json = serde_json::to_string_pretty(&report)? + "\n";
    std::fs::write(a.out.join("soak.json"), &json)?;
    print!("{json}");
    if !report.passed() {
        bail!(
            "the killed run differs from the reference: see {}",
            a.out.join("soak.json").display()
        );
    }
    eprintln!(
        "soak passed: {kills} kills ({in_writes} inside checkpoint writes) over {lives} lives, \
         nothing lost, metrics and evaluations identical"
    );
    Ok(())
}

/// Starts `dreamer train` on `out`, its output appended to `log`.
fn train(exe: &Path, a: &SoakArgs, out: &Path, resume: bool, log: &Path) -> Result<Child> {
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .with_context(|| format!("opening {}", log.display()))?;
    let mut cmd = Command::new(exe);
    cmd.args(["--threads", "1", "train", "--quiet", "--config", &a.config])
        .args(["--track", &a.track, "--seed", &a.seed.to_string()])
        .args(["--steps", &a.steps.to_string()])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(file);
    if resume {
        cmd.arg("--resume");
    } else {
        for s in &a.sets {
            cmd.args(["--set", s]);
        }
    }
    cmd.spawn()
        .with_context(|| format!("starting {}", exe.display()))
}

/// Kills `child` at `deadline`, or (`at_write`) as soon as a checkpoint write is under way
/// (its temporary folder exists), up to 0.4 ms in, and at `deadline` where none comes.
/// `Some(whether a write was under way)` when it was killed, `None` when it exited first.
fn kill_at(
    child: &mut Child,
    run: &Path,
    at_write: bool,
    deadline: Instant,
    rng: &mut ChaCha8Rng,
) -> Result<Option<bool>> {
    // Only this life's writes count: a killed write leaves its temporary folder behind.
    let born = SystemTime::now();
    loop {
        if child.try_wait()?.is_some() {
            return Ok(None);
        }
        let writing = checkpoint_write_under_way(run, born);
        if (at_write && writing) || Instant::now() >= deadline {
            if writing {
                std::thread::sleep(Duration::from_micros(rng.random_range(0..400)));
            }
            let writing = checkpoint_write_under_way(run, born);
            child.kill()?; // SIGKILL on Unix
            child.wait()?;
            return Ok(Some(writing));
        }
        std::thread::sleep(Duration::from_micros(100));
    }
}

/// Whether a checkpoint's temporary folder (`checkpoints/.step-….tmp`) was written to since
/// `since` and is still there: a write under way.
fn checkpoint_write_under_way(run: &Path, since: SystemTime) -> bool {
    std::fs::read_dir(run.join("checkpoints")).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            e.file_name().to_string_lossy().starts_with(".step-")
                && e.metadata()
                    .and_then(|m| m.modified())
                    .is_ok_and(|t| t >= since)
        })
    })
}

/// The records of a JSONL file without their wall-clock fields.
fn jsonl_without_clocks(path: &Path) -> Result<Vec<Value>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut v: Value = serde_json::from_str(l)
                .with_context(|| format!("{}: a line is not JSON", path.display()))?;
            if let Some(o) = v.as_object_mut() {
                for k in ["wall_s", "fps", "time"] {
                    o.remove(k);
                }
            }
            Ok(v)
        })
        .collect()
}

/// `eval.jsonl` and any `eval_<mode>.jsonl` are the same in both runs.
fn same_evaluations(a: &Path, b: &Path) -> Result<bool> {
    for name in ["eval.jsonl", "eval_mean.jsonl", "eval_best_of_100.jsonl"] {
        let (pa, pb) = (a.join(name), b.join(name));
        if pa.exists() != pb.exists() {
            return Ok(false);
        }
        if pa.exists() && jsonl_without_clocks(&pa)? != jsonl_without_clocks(&pb)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The newest checkpoint of a run directory.
fn final_checkpoint(run: &Path) -> Result<PathBuf> {
    dreamer_agent::checkpoint::list(&run.join("checkpoints"))?
        .pop()
        .with_context(|| format!("{} has no checkpoint", run.display()))
}

fn final_replay_steps(run: &Path) -> Result<u64> {
    let path = final_checkpoint(run)?.join("replay.bin");
    Ok(Replay::load(&path)?.steps())
}

/// The final checkpoints hold the same weights and optimiser state (tensor bytes and header),
/// the same replay and config byte for byte, and the same state but for its wall clock.
fn same_final_checkpoint(a: &Path, b: &Path) -> Result<bool> {
    let (ca, cb) = (final_checkpoint(a)?, final_checkpoint(b)?);
    if ca.file_name() != cb.file_name() {
        return Ok(false);
    }
    let weights = |c: &Path| safetensors_parts(&c.join("weights.safetensors"));
    if weights(&ca)? != weights(&cb)? {
        return Ok(false);
    }
    for file in ["replay.bin", "config.toml"] {
        if std::fs::read(ca.join(file))? != std::fs::read(cb.join(file))? {
            return Ok(false);
        }
    }
    let state = |c: &Path| -> Result<Value> {
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(c.join("state.json"))?)?;
        if let Some(counters) = v.get_mut("counters").and_then(Value::as_object_mut) {
            counters.remove("wall_s");
        }
        Ok(v)
    };
    Ok(state(&ca)? == state(&cb)?)
}

/// A safetensors file as its parsed header and its data bytes. The header is compared as JSON,
/// not as text: the `safetensors` crate writes the metadata entries from a `HashMap`, in an
/// order that differs from process to process.
fn safetensors_parts(path: &Path) -> Result<(Value, Vec<u8>)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let bad = || anyhow::anyhow!("{}: not a safetensors file", path.display());
    let len = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .ok_or_else(bad)?;
    let end = len
        .checked_add(8)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(bad)?;
    let mut header: Value = serde_json::from_slice(&bytes[8..end]).map_err(|_| bad())?;
    // Metadata values are JSON text themselves (optimiser step counts): compare them parsed.
    if let Some(meta) = header
        .get_mut("__metadata__")
        .and_then(Value::as_object_mut)
    {
        for v in meta.values_mut() {
            if let Some(parsed) = v.as_str().and_then(|t| serde_json::from_str(t).ok()) {
                *v = parsed;
            }
        }
    }
    Ok((header, bytes[end..].to_vec()))
}
