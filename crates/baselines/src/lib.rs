//! Baseline drivers to compare learned agents against, all behind [`racing_sim::Policy`].
//!
//! - [`classical`]: hand-written controllers from the F1TENTH literature — follow-the-gap (which
//!   also fills the Dreamer replay buffer before training), the disparity extender, pure pursuit,
//!   vector pursuit and a linear time-varying MPC solved with clarabel.

pub mod classical;
