//! The run layer's errors. Each names the file, key or value it is about; learners wrap them in
//! their own error types.

use std::path::{Path, PathBuf};

/// What can go wrong in the run layer.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A configuration source, stack or override that cannot be read.
    #[error("{0}")]
    Config(String),
    /// A checkpoint that is missing, incomplete or of another shape.
    #[error("{0}")]
    Checkpoint(String),
    /// A file or folder that cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A weights file's error.
    #[error(transparent)]
    Nn(#[from] nn::NnError),
    /// A run-directory record's error.
    #[error(transparent)]
    Eval(#[from] eval::EvalError),
    /// A `--track` or `--start` that does not name a track.
    #[error(transparent)]
    Track(#[from] racing_sim::track::TrackError),
}

impl RunError {
    /// A closure turning an I/O error on `path` into [`RunError::Io`].
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
        move |source| RunError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
