//! eval: one evaluation protocol for every driver, the paper's Table 5 metrics, and the run
//! directory all methods share.
//!
//! - [`protocol`]: the paper's evaluation (grid start, 40 s, no exploration noise, N episodes;
//!   progress = max(laps + lap fraction) per episode, plus lap times, collisions, mean speed).
//! - [`peak`]: evaluation curves → *progress at peak* and *step at peak*, aggregated over seeds.
//! - [`run_dir`]: `config.toml`, `metrics.jsonl`, `eval.jsonl`, `checkpoints/`, `done`.
//! - [`metric_names`]: the `loss/`, `grad_norm/`, `diag/` metric names and the old bare ones.
//! - [`config_text`]: `--set key=value` overrides of TOML configs, the non-finite check.
//! - [`provenance`]: the commit, command line and time stamped into every record.
//! - [`plot`]: progress and reward-loss curves as SVG and PNG, styled like the paper's figures.
//! - [`stats`]: bootstrap intervals over seeds, rliable's interquartile mean and its stratified
//!   bootstrap.
//!
//! Every driver implements [`Policy`] (re-exported from `racing-sim`); learned agents that can
//! sample or take the mode of their action distribution also implement [`Stochastic`].
//!
//! ```no_run
//! use std::sync::Arc;
//! use eval::{EvalProtocol, Policy};
//! use racing_sim::{EnvParams, Obs, Track};
//!
//! struct Straight;
//! impl Policy for Straight {
//!     fn name(&self) -> &str { "straight" }
//!     fn act(&mut self, _: &Obs) -> [f32; 2] { [0.3, 0.0] }
//! }
//!
//! let track = Arc::new(Track::load("austria")?);
//! let result = EvalProtocol::default().evaluate(track, &EnvParams::default(), &mut Straight)?;
//! println!("progress {:.3}", result.aggregate.progress.mean);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod config_text;
mod error;
pub mod metric_names;
pub mod peak;
pub mod plot;
pub mod protocol;
pub mod provenance;
mod rng_state;
pub mod run_dir;
pub mod stats;

pub use error::EvalError;
pub use metric_names::{metric, old_metric_name};
pub use peak::{peak, CurvePoint, Peak, PeakAggregate, Stats};
pub use protocol::{ActMode, EpisodeMetrics, EvalAggregate, EvalProtocol, Evaluation, Stochastic};
pub use provenance::Provenance;
pub use racing_sim::Policy;
pub use rng_state::RngState;
pub use run_dir::{append_jsonl, read_jsonl, EvalRecord, JsonLines, RunDir};
