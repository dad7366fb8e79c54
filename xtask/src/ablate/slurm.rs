//! `--executor slurm`: one sbatch job array for the sweep, one array task per run.
//!
//! The script holds one command line per run (a `case` on `SLURM_ARRAY_TASK_ID`), so a task
//! needs nothing but the shared run directory and the binary's path. Whether a run resumes is
//! decided when the script is written, from the run directories then.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

use super::exec::{args, live_log, Job, Settings};

/// The resources of each array task (`--slurm-*` flags).
#[derive(Clone, Debug)]
pub struct Resources {
    /// `--cpus-per-task`; each run also gets it as `--threads`.
    pub cpus: usize,
    /// `--mem`, e.g. `8G`.
    pub mem: String,
    /// `--time`, e.g. `24:00:00`.
    pub time: String,
    /// `--partition`; the cluster's default when `None`.
    pub partition: Option<String>,
}

impl Default for Resources {
    fn default() -> Self {
        Self {
            cpus: 4,
            mem: "8G".to_string(),
            time: "48:00:00".to_string(),
            partition: None,
        }
    }
}

/// Quotes `s` for a POSIX shell (single quotes; a single quote becomes `'\''`).
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The sbatch script for `jobs` (at least one), writing Slurm's own output and each run's live log
/// under `out/logs/`.
pub fn script(jobs: &[Job], settings: &Settings, res: &Resources, out: &Path) -> String {
    let logs = out.join("logs");
    let mut s = String::from("#!/bin/bash\n");
    s += "#SBATCH --job-name=ablate\n";
    s += &format!("#SBATCH --array=0-{}\n", jobs.len().saturating_sub(1));
    s += &format!("#SBATCH --cpus-per-task={}\n", res.cpus);
    s += &format!("#SBATCH --mem={}\n", res.mem);
    s += &format!("#SBATCH --time={}\n", res.time);
    if let Some(p) = &res.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    s += &format!("#SBATCH --output={}/slurm-%A_%a.out\n", logs.display());
    s += "\n# run DIR LOG CMD...: runs CMD with its output in LOG, then appends LOG to DIR/log.txt\n";
    s += "# (dreamer refuses an existing run directory without --resume, so the log waits outside).\n";
    s += "run() {\n  dir=$1 log=$2\n  shift 2\n  mkdir -p \"$(dirname \"$log\")\"\n";
    s += "  \"$@\" >\"$log\" 2>&1\n  rc=$?\n";
    s += "  if [ -d \"$dir\" ]; then cat \"$log\" >>\"$dir/log.txt\" && rm -f \"$log\"; fi\n";
    s += "  return $rc\n}\n\n";
    s += "case \"$SLURM_ARRAY_TASK_ID\" in\n";
    for (i, job) in jobs.iter().enumerate() {
        let mut cmd = vec![
            quote(&job.dir.display().to_string()),
            quote(&live_log(out, &job.run).display().to_string()),
            quote(&settings.bin.display().to_string()),
        ];
        cmd.extend(args(job, settings).iter().map(|a| quote(a)));
        s += &format!("  {i}) run {} ;;\n", cmd.join(" "));
    }
    s += "  *) echo \"no run for array task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n";
    s
}

/// Submits `script_path` with `sbatch`; returns the job id.
pub fn submit(script_path: &Path) -> anyhow::Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(script_path)
        .output()
        .context("running sbatch (is Slurm installed? see .ci/slurm-setup.sh)")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script_path.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    // `--parsable` prints `id` or `id;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    if id.is_empty() {
        bail!("sbatch printed no job id");
    }
    Ok(id)
}

/// Whether any task of job `id` is still queued or running. A job Slurm no longer knows (squeue
/// exits non-zero once it is purged) counts as finished.
fn active(id: &str) -> anyhow::Result<bool> {
    let out = Command::new("squeue")
        .args(["-h", "-j", id, "-o", "%i"])
        .output()
        .context("running squeue")?;
    Ok(out.status.success() && !String::from_utf8_lossy(&out.stdout).trim().is_empty())
}

/// Polls every `every` until no task of job `id` is queued or running, printing how many runs
/// have their `done` marker as it goes.
pub fn wait(id: &str, jobs: &[Job], every: Duration) -> anyhow::Result<()> {
    let start = Instant::now();
    let mut last = usize::MAX;
    loop {
        let done = jobs.iter().filter(|j| j.dir.join("done").exists()).count();
        if done != last {
            eprintln!(
                "slurm job {id}: {done}/{} runs done after {:.0} s",
                jobs.len(),
                start.elapsed().as_secs_f64()
            );
            last = done;
        }
        if !active(id)? {
            return Ok(());
        }
        std::thread::sleep(every);
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::ablate::grid::grid;

    #[test]
    fn script_has_one_array_task_and_one_command_per_run() {
        let out = PathBuf::from("/shared/sweep");
        let jobs: Vec<Job> = grid(2)
            .into_iter()
            .take(5)
            .enumerate()
            .map(|(i, run)| Job {
                dir: out.join(run.name()),
                run,
                resume: i == 3,
            })
            .collect();
        let settings = Settings {
            bin: PathBuf::from("/opt/it's/dreamer"),
            config: PathBuf::from("/repo/experiments/configs/cpu.toml"),
            budget: Some(2000),
            threads: 4,
            grid_keys: true,
        };
        let res = Resources {
            partition: Some("gpu".into()),
            ..Resources::default()
        };
        let s = script(&jobs, &settings, &res, &out);
        assert!(s.starts_with("#!/bin/bash\n"));
        for line in [
            "#SBATCH --array=0-4",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --mem=8G",
            "#SBATCH --partition=gpu",
            "#SBATCH --output=/shared/sweep/logs/slurm-%A_%a.out",
        ] {
            assert!(s.lines().any(|l| l == line), "missing {line}");
        }
        let commands: Vec<&str> = s.lines().filter(|l| l.contains(") run ")).collect();
        assert_eq!(commands.len(), 5);
        for (i, (c, job)) in commands.iter().zip(&jobs).enumerate() {
            assert!(c
                .trim_start()
                .starts_with(&format!("{i}) run '{}'", job.dir.display())));
            assert!(c.contains(r"'/opt/it'\''s/dreamer' 'train'"), "{c}");
            assert!(c.contains(&format!("'--seed' '{}'", job.run.seed)));
            assert!(c.contains("'--steps' '2000'") && c.contains("'--threads' '4'"));
            assert_eq!(c.contains("'--resume'"), i == 3, "{c}");
            assert!(c.ends_with(" ;;"));
        }
        // Every `case` arm is closed and the fallback exits non-zero.
        assert!(s.contains("*) echo") && s.trim_end().ends_with("esac"));
    }

    #[test]
    fn quoting_survives_the_shell() {
        let arg = "a b'c$HOME";
        let out = Command::new("sh")
            .arg("-c")
            .arg(format!("printf %s {}", quote(arg)))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&out.stdout), arg);
    }
}
