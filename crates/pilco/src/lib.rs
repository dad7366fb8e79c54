//! PILCO (Deisenroth & Rasmussen, ICML 2011; Deisenroth, PhD thesis, KIT 2010).

pub mod error;
pub mod gp;
pub mod linalg;
pub mod moment_matching;
pub mod optim;
pub mod scalar;
#[cfg(test)]
mod testutil;

pub use error::{PilcoError, Result};
pub use gp::{negative_log_marginal_likelihood, Gp, GpFitConfig, GpHyperparameters};
pub use linalg::Mat;
pub use moment_matching::GaussianMap;
pub use optim::{minimize_lbfgs, LbfgsConfig, Minimum};
pub use scalar::{Dual, Scalar};
