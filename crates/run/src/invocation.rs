//! `invocations.jsonl`: one line per `train` started or resumed on a run directory, so that a
//! number can be traced to the code, command line, machine arithmetic and seed that made it.

use std::path::Path;

use eval::Provenance;
use serde::{Deserialize, Serialize};

use crate::RunError;

/// The file name inside the run directory.
pub const INVOCATIONS: &str = "invocations.jsonl";

/// One line of `invocations.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Invocation {
    /// Command line, working directory, commit, dirty tree, time.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// `--track`, as given.
    pub track: String,
    /// `--start`, for a ROS map track.
    #[serde(default)]
    pub start: Option<String>,
    /// The run seed.
    pub seed: u64,
    /// Whether it continued the run from a checkpoint.
    pub resume: bool,
    /// The checkpoint's step it continued from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed_from: Option<u64>,
    /// The agent-step budget of this invocation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<u64>,
    /// The arithmetic the products ran in (`nn::compute::active`).
    #[serde(default)]
    pub compute: String,
}

impl Invocation {
    /// This process's invocation on `track` with `seed`.
    pub fn capture(track: &str, start: Option<&str>, seed: u64, resume: bool) -> Self {
        Invocation {
            provenance: Provenance::capture(),
            track: track.to_string(),
            start: start.map(str::to_string),
            seed,
            resume,
            resumed_from: None,
            budget: None,
            compute: nn::compute::active().name().to_string(),
        }
    }

    /// Appends the line to `run/invocations.jsonl`, creating the directory.
    ///
    /// # Errors
    /// [`RunError::Io`] or [`RunError::Eval`] naming the file.
    pub fn append(&self, run: &Path) -> Result<(), RunError> {
        std::fs::create_dir_all(run).map_err(RunError::io(run))?;
        eval::append_jsonl(&run.join(INVOCATIONS), self)?;
        Ok(())
    }
}

/// The fields of the first line that a resume must repeat. Model-free runs of before the shared
/// layout nest their provenance; these three fields sit at the top in both.
#[derive(Deserialize)]
struct Started {
    track: String,
    seed: u64,
    #[serde(default)]
    start: Option<String>,
}

/// Refuses to resume the run in `run` with another `--track`, `--start` or `--seed` than its
/// first invocation's. A run without `invocations.jsonl` passes.
///
/// # Errors
/// [`RunError::Config`] naming the run and both command lines' values.
pub fn check_resume(
    run: &Path,
    track: &str,
    start: Option<&str>,
    seed: u64,
) -> Result<(), RunError> {
    let path = run.join(INVOCATIONS);
    if !path.exists() {
        return Ok(());
    }
    let Some(first) = eval::read_jsonl::<Started>(&path)?
        .records
        .into_iter()
        .next()
    else {
        return Ok(());
    };
    if first.track != track || first.seed != seed || first.start.as_deref() != start {
        let start_arg = |s: Option<&str>| s.map_or(String::new(), |s| format!(" --start {s}"));
        return Err(RunError::Config(format!(
            "{} was started with --track {}{} --seed {}; resume it with the same (got --track {track}{} --seed {seed})",
            run.display(),
            first.track,
            start_arg(first.start.as_deref()),
            first.seed,
            start_arg(start),
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resume_must_repeat_the_first_track_start_and_seed() {
        let dir = std::env::temp_dir().join(format!("run-invocation-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        check_resume(&dir, "austria", None, 0).unwrap();
        Invocation::capture("austria", None, 3, false)
            .append(&dir)
            .unwrap();
        check_resume(&dir, "austria", None, 3).unwrap();
        let e = check_resume(&dir, "columbia", None, 3)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("started with --track austria --seed 3")
                && e.contains("got --track columbia --seed 3"),
            "{e}"
        );
        assert!(check_resume(&dir, "austria", Some("1,2,0"), 3).is_err());
        assert!(check_resume(&dir, "austria", None, 4).is_err());
        // Both line formats read back: the flat one written here, the nested one of older
        // model-free runs.
        let line = std::fs::read_to_string(dir.join(INVOCATIONS)).unwrap();
        let back: Invocation = serde_json::from_str(line.trim()).unwrap();
        assert_eq!(
            (back.track.as_str(), back.seed, back.resume),
            ("austria", 3, false)
        );
        let nested = dir.join("nested");
        std::fs::create_dir_all(&nested).unwrap();
        std::fs::write(
            nested.join(INVOCATIONS),
            "{\"provenance\":{\"argv\":[],\"cwd\":\"\",\"git_commit\":\"x\",\"git_dirty\":false,\"unix_time\":1},\"track\":\"columbia\",\"seed\":1,\"budget\":5,\"resumed_from\":null}\n",
        )
        .unwrap();
        check_resume(&nested, "columbia", None, 1).unwrap();
        assert!(check_resume(&nested, "columbia", None, 2).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
