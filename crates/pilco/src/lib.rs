//! PILCO — probabilistic inference for learning control (Deisenroth & Rasmussen, ICML 2011;
//! M. P. Deisenroth, *Efficient Reinforcement Learning using Gaussian Processes*, PhD thesis,
//! KIT 2010): the mathematical core, independent of any task.
//!
//! PILCO learns a GP model of the dynamics, predicts the Gaussian state distribution a policy
//! induces over a horizon by exact moment matching, and improves the policy by gradient descent
//! on the predicted expected cost. Sections below are the paper's (P) and the thesis' (T).
//!
//! | module | what it implements | tests check |
//! |---|---|---|
//! | [`gp`] | SE-ARD GP regression, one GP per output on shared inputs (P §2.1, T §2.1–2.2); NLML and its analytic gradient (GPML eqs. 5.8–5.9); L-BFGS fitting with seeded restarts and PILCO's hyperparameter curb | a short length-scale for a relevant input and a long one for an irrelevant one; NLML and curb gradients vs finite differences; the curb bounds SNR and length-scales |
//! | [`moment_matching`] | exact mean, covariance and input–output covariance of a GP under a Gaussian input (P eqs. 14–23, T §2.3.2–2.3.3) | mean, covariance and cross-covariance vs 40k Monte Carlo samples within 4 standard errors; S → 0 reduces to the pointwise prediction; the f64-moment evaluation of the covariance gives the same values and derivatives as all-dual evaluation; a [`MomentCache`] is reused only at its own point and model |
//! | [`sparse_gp`] | FITC sparse GP with M inducing inputs (Snelson & Ghahramani 2006; Quiñonero-Candela & Rasmussen 2005), in the exact GP's predictor form so the same moment matching applies; [`DynamicsModel`] abstracts over both | FITC with all inputs inducing equals the exact GP; moment matching vs Monte Carlo; a fitted FITC predicts the true function; a rollout with FITC dynamics matches the exact one |
//! | [`controller`] | linear policy u = Wx + b (T §3.5.1) and RBF policy, a deterministic GP mean (T §3.5.2), moment matched | each vs 40k Monte Carlo samples |
//! | [`saturation`] | sine squashing u_max·sin(u), moment matched (P §2.2, T §3.5.3, App. A.1) | vs 50k Monte Carlo samples |
//! | [`cost`] | saturating cost 1 − exp(−½(x−t)ᵀW(x−t)), its exact mean and variance (P eq. 25, T §3.4) | vs 50k Monte Carlo samples; S = 0 gives the pointwise cost |
//! | [`rollout`] | one PILCO step (P eqs. 10–12, T §3.3), the horizon rollout J(θ) = Σ E[c(x_t)], dJ/dθ by forward-mode dual numbers, L-BFGS policy optimisation (T §3.6) | dJ/dθ of a 10-step rollout vs central finite differences; optimisation lowers predicted and true cost on a toy linear plant |
//! | [`agent`] | the PILCO loop (P Alg. 1, T Alg. 2): record transitions, fit dynamics (exact or FITC above a size threshold), optimise the policy, act | two learning iterations from one random episode cut the true episode cost; bit-identical results for the same seed |
//! | [`scalar`] | the [`Scalar`] abstraction and the forward-mode [`Dual`] number the maths is generic over | dual derivatives vs hand derivatives |
//! | [`linalg`], [`optim`] | small dense Cholesky/LU over any scalar; L-BFGS with Armijo backtracking | solves and determinants; Rosenbrock |
//!
//! Typical use: fit [`Gp`] to transitions ((x_t, u_t) ↦ x_{t+1} − x_t), build a
//! [`PolicyObjective`] with the initial-state distribution, a [`SaturatingCost`] and an optional
//! [`SineSaturation`], and call [`PolicyObjective::optimize_controller`] on an
//! [`RbfController`] or [`LinearController`]; act with [`Controller::act`] and
//! [`SineSaturation::apply`]. Everything is `f64`, deterministic given seeds, and returns
//! [`PilcoError`] rather than panicking on bad input.

pub mod agent;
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
pub mod sparse_gp;
#[cfg(test)]
mod testutil;

pub use agent::{LearnedDynamics, Pilco, PilcoParams};
pub use controller::{Controller, LinearController, RbfController, RBF_POLICY_NOISE_STD};
pub use cost::SaturatingCost;
pub use error::{PilcoError, Result};
pub use gp::{
    negative_log_marginal_likelihood, Gp, GpFitConfig, GpHyperparameters, HyperparameterCurb,
};
pub use linalg::Mat;
pub use moment_matching::{DynamicsModel, GaussianMap, MomentCache};
pub use optim::{minimize_lbfgs, LbfgsConfig, Minimum};
pub use rollout::{PolicyObjective, StateBelief, GRADIENT_LANES};
pub use saturation::SineSaturation;
pub use scalar::{Dual, Scalar};
pub use sparse_gp::{SparseGp, SparseGpFitConfig, INDUCING_JITTER};
