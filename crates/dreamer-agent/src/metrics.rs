//! What a training step reports: its named scalar losses, gradient norms and diagnostics. Its own
//! module so that the agent's update and the diagnostics both use it without depending on each
//! other.

use std::collections::BTreeMap;

/// Named scalars of one training step: `loss/<term>` (each named term of the world model's, the
/// actor's and the value's loss, and their totals `loss/model`, `loss/actor`, `loss/value`),
/// `grad_norm/<module>` (the three gradient norms before clipping) and `diag/<name>`
/// ([`crate::diagnostics`]). Lines written before these prefixes have bare names; readers look
/// names up with [`eval::metric`], which reads both.
pub type Losses = BTreeMap<String, f32>;
