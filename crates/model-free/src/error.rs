//! Errors of the model-free learners.

use std::path::PathBuf;

/// What can go wrong while configuring, training, checkpointing or evaluating a learner.
#[derive(Debug, thiserror::Error)]
pub enum MfError {
    /// A config file, preset or override is malformed or holds a bad value.
    #[error("config: {0}")]
    Config(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A checkpoint is missing, malformed or does not fit the config.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A loss or gradient became NaN or infinite.
    #[error("training diverged: {0}")]
    Diverged(String),
    /// The scan could not be encoded.
    #[error("observation: {0}")]
    Obs(#[from] lidar_encode::EncodeError),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] racing_sim::SimError),
    /// Evaluation or the run directory failed.
    #[error(transparent)]
    Eval(#[from] eval::EvalError),
    /// The compute core failed (checkpoint I/O, autodiff).
    #[error(transparent)]
    Nn(#[from] nn::NnError),
}

impl MfError {
    /// An [`MfError::Io`] for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}

impl From<run::RunError> for MfError {
    fn from(e: run::RunError) -> Self {
        match e {
            run::RunError::Config(m) => MfError::Config(m),
            run::RunError::Checkpoint(m) => MfError::Checkpoint(m),
            run::RunError::Io { path, source } => MfError::Io { path, source },
            run::RunError::Nn(e) => MfError::Nn(e),
            run::RunError::Eval(e) => MfError::Eval(e),
            run::RunError::Track(e) => MfError::Sim(e.into()),
        }
    }
}
