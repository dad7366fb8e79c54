//! Optimisers, gradient clipping and target networks.

mod adam;
mod clip;
mod target;

pub(crate) use adam::adam_moments;
pub use adam::{Adam, AdamConfig, ParamGroup};
pub use clip::{clip_grad_norm, grad_norm};
pub use target::Target;
