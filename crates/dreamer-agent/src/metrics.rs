//! What a training step reports: its named scalar losses, gradient norms and diagnostics. Its own
//! module so that the agent's update and the diagnostics both use it without depending on each
//! other.

use std::collections::BTreeMap;

/// Named scalar losses of one training step (`model`, `image`, `reward`, `pcont`, `div`,
/// `actor`, `value`, `return`, and the three gradient norms before clipping).
pub type Losses = BTreeMap<String, f32>;
