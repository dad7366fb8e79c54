//! The run directory every method writes, so one reader serves tables and plots of all of them:
//!
//! ```text
//! <run>/config.toml     the run's configuration, written once when the run is created
//! <run>/metrics.jsonl   training metrics, one JSON object per line (method-defined fields)
//! <run>/eval.jsonl      one EvalRecord per evaluation
//! <run>/checkpoints/    the method's checkpoints
//! <run>/done            present once the run has finished (written atomically)
//! <run>/SYNTHETIC       present when the records are made up (tests, layout demos), saying by
//!                       what; tables and plots of such runs say so
//! ```
//!
//! A line of a JSON-lines file counts once its newline is written. A run killed mid-write can
//! leave an unterminated last line: readers drop it when it does not parse (and report it in
//! [`JsonLines::truncated`]), and the next append removes it before writing, so the file never
//! holds a torn line in the middle. Any other line that does not parse is an error naming the file
//! and line.

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::peak::CurvePoint;
use crate::protocol::{EpisodeMetrics, Evaluation};
use crate::EvalError;

/// File name of the configuration.
pub const CONFIG: &str = "config.toml";
/// File name of the training metrics.
pub const METRICS: &str = "metrics.jsonl";
/// File name of the evaluation records.
pub const EVAL: &str = "eval.jsonl";
/// Directory name of the checkpoints.
pub const CHECKPOINTS: &str = "checkpoints";
/// File name of the completion marker.
pub const DONE: &str = "done";
/// File name of the marker of a run whose records are made up, not measured.
pub const SYNTHETIC: &str = "SYNTHETIC";

/// One line of `eval.jsonl`: an evaluation after `step` environment steps of training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRecord {
    /// Environment steps of training before the evaluation.
    pub step: u64,
    /// Mean progress over the episodes: the point of the evaluation curve.
    pub progress: f32,
    /// The episodes.
    pub episodes: Vec<EpisodeMetrics>,
}

impl EvalRecord {
    /// The record of `evaluation` after `step` training steps.
    pub fn new(step: u64, evaluation: &Evaluation) -> Self {
        Self {
            step,
            progress: evaluation.aggregate.progress.mean as f32,
            episodes: evaluation.episodes.clone(),
        }
    }

    /// The record's point on the evaluation curve.
    pub fn point(&self) -> CurvePoint {
        CurvePoint {
            step: self.step,
            progress: self.progress,
        }
    }
}

/// The records of a JSON-lines file.
#[derive(Clone, Debug, PartialEq)]
pub struct JsonLines<T> {
    /// The complete records, in file order.
    pub records: Vec<T>,
    /// Line number (from 1) of an unterminated last line that did not parse and was dropped.
    pub truncated: Option<usize>,
}

/// Reads the JSON-lines file at `path`. A missing file has no records (a run that has not logged
/// yet); blank lines are skipped.
pub fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<JsonLines<T>, EvalError> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(EvalError::io(path)(e)),
    };
    let terminated = text.is_empty() || text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    let mut out = JsonLines {
        records: Vec::with_capacity(lines.len()),
        truncated: None,
    };
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(line) {
            Ok(r) => out.records.push(r),
            Err(_) if !terminated && i + 1 == lines.len() => out.truncated = Some(i + 1),
            Err(source) => {
                return Err(EvalError::Malformed {
                    path: path.to_path_buf(),
                    line: i + 1,
                    source,
                })
            }
        }
    }
    Ok(out)
}

/// Appends `record` as one line to the JSON-lines file at `path`, creating it if needed.
///
/// An unterminated last line left by a killed writer is first completed with its newline when it
/// parses as JSON and cut off when it does not, matching what [`read_jsonl`] makes of it.
pub fn append_jsonl<T: Serialize>(path: &Path, record: &T) -> Result<(), EvalError> {
    let mut line = serde_json::to_string(record).map_err(EvalError::Serialize)?;
    line.push('\n');
    let io = EvalError::io(path);
    let mut file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(path)
        .map_err(EvalError::io(path))?;
    repair_tail(&mut file).map_err(EvalError::io(path))?;
    // One write of the whole line: a concurrent reader sees either none or (most of) it.
    file.write_all(line.as_bytes())
        .and_then(|()| file.flush())
        .map_err(io)
}

/// Makes `file` end with a newline or be empty (see [`append_jsonl`]).
fn repair_tail(file: &mut File) -> std::io::Result<()> {
    let len = file.seek(SeekFrom::End(0))?;
    if len == 0 {
        return Ok(());
    }
    let mut last = [0u8];
    file.seek(SeekFrom::End(-1))?;
    file.read_exact(&mut last)?;
    if last[0] == b'\n' {
        return Ok(());
    }
    let mut bytes = Vec::new();
    file.seek(SeekFrom::Start(0))?;
    file.read_to_end(&mut bytes)?;
    let start = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    if serde_json::from_slice::<serde_json::Value>(&bytes[start..]).is_ok() {
        file.write_all(b"\n")
    } else {
        file.set_len(start as u64)
    }
}

/// Writes `contents` to `path` so that readers see either nothing or all of it: a temporary file
/// in the same directory, synced, then renamed over `path`.
fn write_atomic(path: &Path, contents: &str) -> Result<(), EvalError> {
    let tmp = path.with_extension("tmp");
    let mut f = File::create(&tmp).map_err(EvalError::io(&tmp))?;
    f.write_all(contents.as_bytes())
        .and_then(|()| f.sync_all())
        .map_err(EvalError::io(&tmp))?;
    fs::rename(&tmp, path).map_err(EvalError::io(path))
}

/// A run directory (see the module docs for its layout).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// Creates the run directory `root` with its configuration `config` (TOML text, rendered by
    /// the method that owns the run) and an empty `checkpoints/`.
    ///
    /// Reopening an existing run with the same configuration succeeds (resuming); a different
    /// one is [`EvalError::ConfigMismatch`], so two runs never mix their records.
    pub fn create(root: impl Into<PathBuf>, config: &str) -> Result<Self, EvalError> {
        let dir = Self { root: root.into() };
        fs::create_dir_all(dir.checkpoints_dir()).map_err(EvalError::io(dir.checkpoints_dir()))?;
        let path = dir.config_path();
        match fs::read_to_string(&path) {
            Ok(existing) if existing == config => Ok(dir),
            Ok(_) => Err(EvalError::ConfigMismatch { path }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                write_atomic(&path, config)?;
                Ok(dir)
            }
            Err(e) => Err(EvalError::io(path)(e)),
        }
    }

    /// Opens an existing run directory (one with a `config.toml`).
    pub fn open(root: impl Into<PathBuf>) -> Result<Self, EvalError> {
        let dir = Self { root: root.into() };
        if !dir.config_path().is_file() {
            return Err(EvalError::NotARunDir { path: dir.root });
        }
        Ok(dir)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// `config.toml`.
    pub fn config_path(&self) -> PathBuf {
        self.root.join(CONFIG)
    }

    /// `metrics.jsonl`.
    pub fn metrics_path(&self) -> PathBuf {
        self.root.join(METRICS)
    }

    /// `eval.jsonl`.
    pub fn eval_path(&self) -> PathBuf {
        self.root.join(EVAL)
    }

    /// `checkpoints/`.
    pub fn checkpoints_dir(&self) -> PathBuf {
        self.root.join(CHECKPOINTS)
    }

    /// `done`.
    pub fn done_path(&self) -> PathBuf {
        self.root.join(DONE)
    }

    /// The configuration text.
    pub fn config(&self) -> Result<String, EvalError> {
        fs::read_to_string(self.config_path()).map_err(EvalError::io(self.config_path()))
    }

    /// Appends a training-metrics record (any serialisable object) to `metrics.jsonl`.
    pub fn append_metrics<T: Serialize>(&self, record: &T) -> Result<(), EvalError> {
        append_jsonl(&self.metrics_path(), record)
    }

    /// Reads `metrics.jsonl`.
    pub fn read_metrics<T: DeserializeOwned>(&self) -> Result<JsonLines<T>, EvalError> {
        read_jsonl(&self.metrics_path())
    }

    /// Appends an evaluation record to `eval.jsonl`.
    pub fn append_eval(&self, record: &EvalRecord) -> Result<(), EvalError> {
        append_jsonl(&self.eval_path(), record)
    }

    /// Reads `eval.jsonl`.
    pub fn read_eval(&self) -> Result<JsonLines<EvalRecord>, EvalError> {
        read_jsonl(&self.eval_path())
    }

    /// The evaluation curve of the run, in file order.
    pub fn eval_curve(&self) -> Result<Vec<CurvePoint>, EvalError> {
        Ok(self
            .read_eval()?
            .records
            .iter()
            .map(EvalRecord::point)
            .collect())
    }

    /// The files in `checkpoints/`, sorted by name (name them so that this is step order, e.g.
    /// zero-padded steps).
    pub fn checkpoints(&self) -> Result<Vec<PathBuf>, EvalError> {
        let dir = self.checkpoints_dir();
        let mut files = Vec::new();
        for entry in fs::read_dir(&dir).map_err(EvalError::io(&dir))? {
            let path = entry.map_err(EvalError::io(&dir))?.path();
            if path.is_file() {
                files.push(path);
            }
        }
        files.sort();
        Ok(files)
    }

    /// Marks the run finished, atomically; `summary` is free text stored in the marker.
    pub fn mark_done(&self, summary: &str) -> Result<(), EvalError> {
        write_atomic(&self.done_path(), summary)
    }

    /// Whether the run has finished.
    pub fn is_done(&self) -> bool {
        self.done_path().is_file()
    }

    /// `SYNTHETIC`.
    pub fn synthetic_path(&self) -> PathBuf {
        self.root.join(SYNTHETIC)
    }

    /// Marks the run's records as made up, atomically; `origin` says what made them.
    pub fn mark_synthetic(&self, origin: &str) -> Result<(), EvalError> {
        write_atomic(&self.synthetic_path(), origin)
    }

    /// What made the run's records, when they are made up (the `SYNTHETIC` marker's text);
    /// `None` for a real run.
    pub fn synthetic(&self) -> Result<Option<String>, EvalError> {
        let path = self.synthetic_path();
        match fs::read_to_string(&path) {
            Ok(origin) => Ok(Some(origin.trim().to_string())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(EvalError::io(path)(e)),
        }
    }
}
