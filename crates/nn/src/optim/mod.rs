//! Optimisers and gradient clipping.

mod adam;
mod clip;

pub(crate) use adam::adam_moments;
pub use adam::{Adam, AdamConfig, ParamGroup};
pub use clip::{clip_grad_norm, grad_norm};
