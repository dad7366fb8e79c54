//! Errors of the evaluation crate.

use std::path::PathBuf;

/// What can go wrong while evaluating a driver or reading and writing a run directory.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A complete (newline-terminated) line of a JSON-lines file is not a valid record.
    #[error("{path}:{line}: malformed record: {source}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The line number, counting from 1.
        line: usize,
        /// Why it did not parse.
        source: serde_json::Error,
    },
    /// A record could not be serialised to JSON.
    #[error("serialising a record: {0}")]
    Serialize(#[source] serde_json::Error),
    /// A directory given as a run directory has no `config.toml`.
    #[error("{path} is not a run directory (no config.toml)")]
    NotARunDir {
        /// The directory.
        path: PathBuf,
    },
    /// A run directory already holds a different configuration than the one it is created with.
    #[error("{path} already holds a different configuration; use a new run directory")]
    ConfigMismatch {
        /// The existing `config.toml`.
        path: PathBuf,
    },
    /// The protocol's parameters or the environment it was given do not fit together.
    #[error("invalid evaluation protocol: {0}")]
    Protocol(String),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] racing_sim::SimError),
}

impl EvalError {
    /// An [`EvalError::Io`] for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}
