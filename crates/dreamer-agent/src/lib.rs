//! DreamerV1 and the proposed LiDAR Dreamer for F1TENTH racing: a world model learned from
//! replayed episodes and an actor-critic learned in its imagination, trained against
//! `racing-sim` on a CPU.
//!
//! The observation model (`lidar`, `lidaroccupancy`, `polarbarchart`), the recurrent cell
//! (`gru`, `ls3c`) and the prior/posterior divergence (`kl`, `hellinger`, `dcd`) are chosen in
//! the config. The paper's proposed method is `polarbarchart + ls3c + dcd`; the DreamerV1
//! baselines are `lidar` / `lidaroccupancy` with `gru + kl`.
//!
//! - [`config`]: every knob in one TOML file (`experiments/configs/{paper,cpu,debug}.toml`);
//! - [`obs`]: scan → encoder input and reconstruction target;
//! - [`networks`], [`scalar_head`], [`world_model`], [`actor`], [`behavior`], [`return_norm`]: the
//!   model and its losses, each a list of named terms weighed by scales from the config
//!   ([`losses`]);
//! - [`agent`]: parameters, optimisers, one training step, acting ([`racing_sim::Policy`]);
//! - [`replay`], [`checkpoint`], [`train`]: the run.
//!
//! ```no_run
//! use std::sync::Arc;
//! use dreamer_agent::{train::{Silent, TrainOptions, Trainer}, DreamerConfig};
//! use racing_sim::Track;
//!
//! let config = DreamerConfig::load("cpu", &["model.obs=polarbarchart".into()])?;
//! let opts = TrainOptions {
//!     config,
//!     track: Arc::new(Track::load("austria")?),
//!     seed: 0,
//!     out: "runs/example".into(),
//!     resume: false,
//!     steps: Some(20_000),
//!     stop_after: None,
//! };
//! Trainer::new(&opts)?.run(None, &mut Silent)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod actor;
pub mod agent;
pub mod behavior;
pub mod checkpoint;
pub mod compute;
pub mod config;
pub mod diagnostics;
mod error;
pub mod losses;
pub mod metrics;
pub mod networks;
pub mod obs;
pub mod replay;
pub mod return_norm;
pub mod scalar_head;
pub mod slow_value;
pub mod train;
pub mod world_model;

pub use actor::ActorDist;
pub use agent::Agent;
pub use compute::ComputeChoice;
pub use config::{
    DreamerConfig, EvalAction, HeadsConfig, MeanRegScale, ModelConfig, ObsKind, PrefillPolicy,
    ReturnNorm, ScalarDist, ScheduleConfig, TrainConfig,
};
pub use error::AgentError;
pub use metrics::Losses;
pub use replay::Sampling;
