//! PILCO (Deisenroth & Rasmussen, ICML 2011) on the racing task: the `pilco` crate's GP
//! dynamics, moment matching, RBF policy and saturating cost, driven on racing-sim through the
//! shared run layer (`run`) and evaluated on the paper's protocol (`eval`).
//!
//! | module | what |
//! |---|---|
//! | [`state`] | the five-number centreline state (speed, lateral offset, heading error, yaw rate, curvature ahead) and its standardisation |
//! | [`config`] | every adaptation as a configuration key; the `pilco` preset |
//! | [`driver`] | the learned policy as a [`racing_sim::Policy`] |
//! | [`learner`] | random episodes and one learning iteration: fit, optimise, drive |
//! | [`trainer`] | the run: budget in real agent steps, evaluations, metrics, checkpoints |
//! | [`checkpoint`] | the checkpoint's files and the policy read back for `eval` |

pub mod checkpoint;
pub mod config;
pub mod driver;
mod error;
pub mod learner;
pub mod state;
mod tensors;
pub mod trainer;

pub use config::PilcoConfig;
pub use error::{PilcoRacingError, Result};
pub use trainer::Trainer;
