//! Baseline drivers to compare learned agents against, all behind [`racing_sim::Policy`].
//!
//! - [`classical`]: hand-written controllers from the F1TENTH literature, starting with
//!   follow-the-gap, the driver that also fills the Dreamer replay buffer before training.

pub mod classical;
