//! Distances between the prior `p(s_t | s_{t−1}, a_{t−1})` and the posterior `q(s_t | s_{t−1}, o_t)`
//! of a world model, for the diagonal Gaussian latents of DreamerV1 ([`gaussian`]) and the
//! categorical latents of DreamerV2/V3 ([`categorical`]), and the training loss built from them
//! with free nats and optional KL balancing ([`DivergenceConfig`]).
//!
//! The paper's Displacement-Covariance Distance (eq. 4) is implemented as an optimal-transport
//! distance between Gaussians, [`gaussian::dcd`] = `‖μ_p − μ_q‖₂ + B(Σ_p, Σ_q)` with the Bures
//! distance `B`; the mapping of the paper's words to these terms is in `docs/rssm.md` and on
//! [`gaussian::dcd`]. [`full`] has f64 full-covariance versions (faer matrix square roots) that
//! the diagonal ones are tested against.
//!
//! ```
//! use divergence::gaussian::{dcd, kl};
//! use nn::{dist::Normal, tape, Tensor};
//!
//! let t = tape();
//! let p = Normal::new(t.constant(Tensor::from_vec(vec![0.0, 0.0], [1, 2])),
//!                     t.constant(Tensor::from_vec(vec![1.0, 1.0], [1, 2])));
//! let q = Normal::new(t.constant(Tensor::from_vec(vec![3.0, 4.0], [1, 2])),
//!                     t.constant(Tensor::from_vec(vec![1.0, 1.0], [1, 2])));
//! // Equal spreads: only the displacement ‖(3, 4)‖ = 5 remains.
//! assert!((dcd(&p, &q).item() - 5.0).abs() < 1e-6);
//! assert!((kl(&q, &p).item() - 12.5).abs() < 1e-5);
//! ```

pub mod categorical;
mod config;
pub mod full;
pub mod gaussian;
pub mod ops;

pub use config::{DivLoss, DivergenceConfig, DivergenceKind, UnknownDivergence};
