//! Table 5's "progress in racecar_gym" column: a learned cell's shipped policy driven in
//! PyBullet's racecar_gym by `experiments/fidelity/policy_transfer.py` (docs/fidelity.md).
//!
//! The transfer records (`transfer_*.json` under `--transfer-dir`) name each policy by its
//! folder. A cell's entry is the record whose policy folder is the cell's seed-0 run's
//! `policy/`, matched on the path from `experiments/results/` on (the records hold the absolute
//! path of the machine that made them), on the cell's own track. With several records of one
//! policy the last file in name order wins.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::Value;

/// One policy's racecar_gym evaluation on one track.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct RacecarGym {
    /// Mean progress over the episodes.
    pub progress: f64,
    /// Episodes that ended at a wall.
    pub crashes: u64,
    /// Episodes.
    pub episodes: u64,
    /// The transfer record it came from.
    pub file: PathBuf,
}

impl RacecarGym {
    /// The cell: `0.4840 (5/5 crash)`.
    pub fn text(&self) -> String {
        format!(
            "{:.4} ({}/{} crash)",
            self.progress, self.crashes, self.episodes
        )
    }
}

/// The transfer records under `dir`: every `(policy folder, track, evaluation)`.
pub(super) struct TransferRecords {
    entries: Vec<(String, String, RacecarGym)>,
}

/// `…/experiments/results/dreamer/x/policy` → `dreamer/x/policy`; a path without that part
/// stays whole.
fn results_relative(path: &str) -> String {
    let p = path.replace('\\', "/");
    let p = p.trim_end_matches('/');
    match p.rfind("experiments/results/") {
        Some(i) => p[i + "experiments/results/".len()..].to_string(),
        None => p.to_string(),
    }
}

impl TransferRecords {
    /// Reads every `transfer_*.json` in `dir` (none when `dir` does not exist).
    ///
    /// # Errors
    /// A record that is not JSON, or whose `policies` entries lack `path` or a track's
    /// `racecar_gym.summary`, names the file and the key.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
            Ok(entries) => entries
                .flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("transfer_") && n.ends_with(".json"))
                })
                .collect(),
            Err(_) => Vec::new(),
        };
        files.sort();
        let mut entries = Vec::new();
        for file in files {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let json: Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not JSON", file.display()))?;
            let Some(policies) = json.get("policies").and_then(Value::as_object) else {
                anyhow::bail!("{}: no `policies` object", file.display());
            };
            for (name, policy) in policies {
                let key = |k: &str| format!("{}: policies.{name}.{k}", file.display());
                let path = policy
                    .get("path")
                    .and_then(Value::as_str)
                    .with_context(|| format!("{} is missing", key("path")))?;
                let Some(tracks) = policy.get("tracks").and_then(Value::as_object) else {
                    anyhow::bail!("{} is missing", key("tracks"));
                };
                for (track, sims) in tracks {
                    let Some(summary) = sims.get("racecar_gym").map(|s| &s["summary"]) else {
                        continue;
                    };
                    let number = |k: &str| {
                        summary.get(k).and_then(Value::as_f64).with_context(|| {
                            format!(
                                "{} is missing",
                                key(&format!("tracks.{track}.racecar_gym.summary.{k}"))
                            )
                        })
                    };
                    entries.push((
                        results_relative(path),
                        track.clone(),
                        RacecarGym {
                            progress: number("progress")?,
                            crashes: number("crashes")? as u64,
                            episodes: number("episodes")? as u64,
                            file: file.clone(),
                        },
                    ));
                }
            }
        }
        Ok(Self { entries })
    }

    /// The racecar_gym evaluation of the policy in `run_dir/policy` on `track`, if recorded.
    pub fn of_run(&self, run_dir: &Path, track: &str) -> Option<&RacecarGym> {
        let want = results_relative(&run_dir.join("policy").to_string_lossy());
        self.entries
            .iter()
            .rev()
            .find(|(policy, t, _)| *policy == want && t == track)
            .map(|(_, _, r)| r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder under the system's temporary directory.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-rg-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn record(dir: &Path, file: &str, policy: &str, progress: f64) {
        let json = format!(
            r#"{{"protocol": "grid start", "policies": {{"p": {{"path": "{policy}", "tracks": {{
                "austria": {{"racing_sim": {{"summary": {{"progress": 0.1}}}},
                             "racecar_gym": {{"summary": {{"progress": {progress}, "min": 0.3,
                                 "max": 0.6, "crashes": 5, "episodes": 5}}}}}}}}}}}}}}"#
        );
        std::fs::write(dir.join(file), json).unwrap();
    }

    #[test]
    fn a_cell_finds_its_policy_by_the_path_under_results() {
        let dir = scratch("match");
        let made_elsewhere = "/home/someone/repo/experiments/results/dreamer/run-a/policy";
        record(&dir, "transfer_a.json", made_elsewhere, 0.484);
        record(
            &dir,
            "transfer_b.json",
            "/x/experiments/results/dreamer/run-b/policy/",
            0.2,
        );
        std::fs::write(dir.join("ftg.json"), "not a transfer record").unwrap();
        let records = TransferRecords::read(&dir).unwrap();
        let run = Path::new("experiments/results/dreamer/run-a");
        let cell = records.of_run(run, "austria").unwrap();
        assert_eq!(cell.text(), "0.4840 (5/5 crash)");
        assert!(records.of_run(run, "columbia").is_none(), "another track");
        assert!(records
            .of_run(Path::new("experiments/results/dreamer/run-c"), "austria")
            .is_none());
        let b = records
            .of_run(
                Path::new("/elsewhere/experiments/results/dreamer/run-b"),
                "austria",
            )
            .unwrap();
        assert_eq!(b.progress, 0.2);
        // A later record of the same policy wins.
        record(&dir, "transfer_c.json", made_elsewhere, 0.5);
        let records = TransferRecords::read(&dir).unwrap();
        assert_eq!(records.of_run(run, "austria").unwrap().progress, 0.5);
    }

    #[test]
    fn a_broken_record_is_named_with_its_key() {
        let dir = scratch("broken");
        std::fs::write(
            dir.join("transfer_bad.json"),
            r#"{"policies": {"p": {"path": "x", "tracks": {"austria": {"racecar_gym": {"summary": {"progress": 1.0}}}}}}}"#,
        )
        .unwrap();
        let err = TransferRecords::read(&dir).err().unwrap().to_string();
        assert!(
            err.contains("transfer_bad.json") && err.contains("racecar_gym.summary.crashes"),
            "{err}"
        );
        assert!(TransferRecords::read(Path::new("/no/such/dir"))
            .unwrap()
            .entries
            .is_empty());
    }
}
