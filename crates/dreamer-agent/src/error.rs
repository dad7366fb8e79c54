//! The agent's errors.

use std::path::{Path, PathBuf};

/// What can go wrong building, training, saving or loading an agent.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A bad config file, key or value.
    #[error("config: {0}")]
    Config(String),
    /// An observation that cannot be encoded.
    #[error("observation: {0}")]
    Obs(String),
    /// A replay that cannot be sampled or read.
    #[error("replay: {0}")]
    Replay(String),
    /// A missing or inconsistent checkpoint.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Training produced a non-finite loss.
    #[error("training diverged: {0}")]
    Diverged(String),
    /// A file-system failure.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The simulator refused a step.
    #[error(transparent)]
    Sim(#[from] racing_sim::SimError),
    /// The evaluation failed.
    #[error(transparent)]
    Eval(#[from] eval::EvalError),
    /// The compute core failed.
    #[error(transparent)]
    Nn(#[from] nn::NnError),
    /// A loss whose named terms and scales differ.
    #[error(transparent)]
    LossScales(#[from] crate::losses::ScaleKeysError),
}

impl AgentError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        AgentError::Io {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    }
}

impl From<run::RunError> for AgentError {
    fn from(e: run::RunError) -> Self {
        match e {
            run::RunError::Config(m) => AgentError::Config(m),
            run::RunError::Checkpoint(m) => AgentError::Checkpoint(m),
            run::RunError::Io { path, source } => AgentError::io(&path, source),
            run::RunError::Nn(e) => AgentError::Nn(e),
            run::RunError::Eval(e) => AgentError::Eval(e),
            run::RunError::Track(e) => AgentError::Sim(e.into()),
        }
    }
}
