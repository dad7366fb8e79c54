//! run: the layer every learner's run goes through, so that a Dreamer, a PPO and an MBPO run
//! are configured, checkpointed, resumed and traced the same way.
//!
//! - [`preset`]: configuration sources stacked in order (`--config dreamerv3 cpu`, a file's
//!   `base = [...]`), then `--set` overrides;
//! - [`checkpoint`]: one checkpoint layout (write, list, resolve, reject-and-fall-back, resume);
//! - [`learner`]: a learner's parameters and named optimisers, saved and loaded from that list;
//! - [`invocation`]: `invocations.jsonl`, how each `train` on a run was started;
//! - [`cli`]: the argument blocks the binaries share;
//! - the run directory itself is [`eval::RunDir`] (`config.toml`, `metrics.jsonl`,
//!   `eval.jsonl`, `checkpoints/`, `done`), re-exported here.

pub mod checkpoint;
pub mod cli;
mod error;
pub mod invocation;
pub mod learner;
pub mod preset;

pub use error::RunError;
pub use eval::{Provenance, RunDir};
pub use invocation::Invocation;
pub use learner::Learner;

// The path `impl_learner!` names nn's types by, so a crate using it needs no `nn` import.
#[doc(hidden)]
pub use nn as __nn;
