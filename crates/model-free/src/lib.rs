//! The paper's model-free baselines (Table 5: PPO, SAC, D4PG, MPO) on `crates/nn`, trained on
//! `racing_sim::VecEnv` and evaluated with the same protocol as every other driver.
//!
//! One file per algorithm holds its whole update, top to bottom ([`ppo`], [`sac`], [`d4pg`],
//! [`mpo`], and [`mbpo`] on SAC with its dynamics model in [`ensemble`]); what they share lives
//! once:
//! - [`obs`]: the Dreamer baselines' normalised scan, optionally min-pooled and standardised;
//! - [`collect`]: VecEnv steps as learner-ready batches, time limits told apart from crashes;
//! - [`nets`]: MLPs from a config, target networks, the critic's state-action input;
//! - [`replay`]: the off-policy ring buffer and the n-step adder, [`experience`] the
//!   off-policy schedule around them (random actions first, updates per step);
//! - [`config`] and [`hyperparams`]: one TOML config with presets, `--set` overrides and validation;
//! - [`train`]: the run loop (metrics, evaluations, checkpoints, exact resume) and
//!   [`driver`], the learner behind `racing_sim::Policy`.
//!
//! ```no_run
//! use std::sync::Arc;
//! use model_free::{config::MfConfig, train::Trainer};
//!
//! let config = MfConfig::load("ppo", &["run.steps=20000".into()])?;
//! let track = Arc::new(racing_sim::Track::load("columbia")?);
//! let steps = config.run.steps;
//! let mut trainer = Trainer::new(config, track, ("columbia", None), 0, "runs/ppo".as_ref(), false, steps)?;
//! trainer.run(steps, |_| {})?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod algorithm;
pub mod checkpoint;
pub mod collect;
pub mod config;
pub mod d4pg;
pub mod driver;
pub mod ensemble;
mod error;
pub mod experience;
pub mod hyperparams;
pub mod mbpo;
pub mod mpo;
pub mod nets;
pub mod obs;
pub mod ppo;
pub mod replay;
pub mod sac;
pub mod train;

pub use algorithm::Algorithm;
pub use config::{Algo, MfConfig};
pub use error::MfError;
