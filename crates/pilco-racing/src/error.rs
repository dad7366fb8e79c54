//! The crate's errors; each names the key, file or value it is about.

/// What can go wrong configuring, training or evaluating PILCO on the racing task.
#[derive(Debug, thiserror::Error)]
pub enum PilcoRacingError {
    /// A configuration key with a bad value, or an unreadable configuration.
    #[error("{0}")]
    Config(String),
    /// A checkpoint that is missing a tensor or holds one of the wrong shape.
    #[error("{0}")]
    Checkpoint(String),
    /// The PILCO core refused its input.
    #[error(transparent)]
    Pilco(#[from] pilco::PilcoError),
    /// The run layer (presets, checkpoints, invocations).
    #[error(transparent)]
    Run(#[from] run::RunError),
    /// The run directory or the evaluation protocol.
    #[error(transparent)]
    Eval(#[from] eval::EvalError),
    /// The simulator.
    #[error(transparent)]
    Sim(#[from] racing_sim::SimError),
}

/// The crate's result type.
pub type Result<T, E = PilcoRacingError> = std::result::Result<T, E>;
