//! Errors of the simulator API.

/// What can go wrong when using an environment.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// An action component was NaN or infinite.
    #[error("action {action:?} is not finite (component {index} is {value}); actions must be finite numbers in [-1, 1]")]
    NonFiniteAction {
        /// The action as given.
        action: [f32; 2],
        /// Which component.
        index: usize,
        /// Its value.
        value: f32,
    },
    /// `step` was called before `reset` or after the episode ended.
    #[error(
        "step called on an environment that needs reset (episode not started or already over)"
    )]
    NeedsReset,
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name}: {why}")]
    InvalidParam {
        /// The parameter.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// The number of actions given to a vectorised environment does not match its size.
    #[error("expected {expected} actions (one per environment), got {got}")]
    ActionCount {
        /// Number of environments.
        expected: usize,
        /// Number of actions given.
        got: usize,
    },
    /// A track failed to load.
    #[error(transparent)]
    Track(#[from] crate::track::TrackError),
    /// Writing a recording failed.
    #[error("recording to {path}: {why}")]
    Record {
        /// File being written.
        path: std::path::PathBuf,
        /// What went wrong.
        why: String,
    },
    /// A data file (recorded reference responses) could not be read.
    #[error("{path}: {why}")]
    Data {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        why: String,
    },
}
