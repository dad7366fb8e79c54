//! PILCO (Deisenroth & Rasmussen, ICML 2011; Deisenroth, PhD thesis, KIT 2010).

pub mod controller;
pub mod cost;
pub mod error;
pub mod gp;
pub mod linalg;
pub mod moment_matching;
pub mod optim;
pub mod rollout;
mod sampling;
pub mod saturation;
pub mod scalar;
#[cfg(test)]
mod testutil;

pub use controller::{Controller, LinearController, RbfController, RBF_POLICY_NOISE_STD};
pub use cost::SaturatingCost;
pub use error::{PilcoError, Result};
pub use gp::{
    negative_log_marginal_likelihood, Gp, GpFitConfig, GpHyperparameters, HyperparameterCurb,
};
pub use linalg::Mat;
pub use moment_matching::GaussianMap;
pub use optim::{minimize_lbfgs, LbfgsConfig, Minimum};
pub use rollout::{PolicyObjective, StateBelief, GRADIENT_LANES};
pub use saturation::SineSaturation;
pub use scalar::{Dual, Scalar};
