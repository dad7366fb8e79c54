//! The recurrent state-space model (RSSM) of DreamerV1, generic over the recurrent cell
//! ([`ls3c::CellKind`]: `"gru"` or `"ls3c"`) and the prior/posterior divergence
//! ([`divergence::DivergenceKind`]: `"kl"`, `"hellinger"`, `"dcd"`, `"w2_squared"`), both chosen
//! by [`RssmConfig`], and over the latent family (DreamerV1's Gaussian, DreamerV2/V3's
//! categoricals).
//!
//! Layers (DreamerV1 `models.py`, `S` stoch, `D` deter, `H` hidden, `A` action, `E` embed):
//!
//! - prior `p(s_t | s_{t−1}, a_{t−1})`: `img1 = ELU(Dense_H([stoch, action]))` → cell → `deter`,
//!   `img2 = ELU(Dense_H(deter))`, `img3 = Dense_2S` → `(μ, softplus(σ̂) + 0.1)`;
//! - posterior `q(s_t | s_{t−1}, o_t)`: `obs1 = ELU(Dense_H([deter, embed]))`, `obs2 = Dense_2S` →
//!   `(μ, softplus(σ̂) + 0.1)`;
//! - feature `[stoch, deter]`.
//!
//! With `S = 30, D = H = 200, A = 2, E = 1080` the model has 568,320 parameters with the GRU and
//! 487,520 with LS3C, the paper's Section 4.2 numbers:
//!
//! ```
//! use rssm::{param_table, RssmConfig};
//! let total = |cell: &str| -> usize {
//!     let cfg = RssmConfig { cell: cell.parse().unwrap(), ..RssmConfig::default() };
//!     param_table(&cfg).iter().map(|(_, n)| n).sum()
//! };
//! assert_eq!(total("gru"), 568_320);
//! assert_eq!(total("ls3c"), 487_520);
//! ```
//!
//! Latents are diagonal Gaussians ([`LatentKind::Gaussian`], DreamerV1) or products of
//! categoricals ([`LatentKind::Categorical`], DreamerV2/V3: straight-through one-hot samples,
//! optional unimix), whose heads emit `S·K` logits instead of `2S` moments. DreamerV2's RSSM at
//! `S = K = 32, D = H = 600` counts the paper's 5,379,848 parameters:
//!
//! ```
//! use rssm::{param_table, LatentKind, RssmConfig};
//! let v2 = RssmConfig {
//!     latent: LatentKind::Categorical, stoch: 32, classes: 32, deter: 600, hidden: 600,
//!     ..RssmConfig::default()
//! };
//! assert_eq!(param_table(&v2).iter().map(|(_, n)| n).sum::<usize>(), 5_379_848);
//! ```

mod config;
mod imagine;
mod model;
mod observe;

pub use config::{HiddenAct, InvalidRssmConfig, LatentKind, RssmConfig};
pub use model::{param_table, Latent, Rssm, State};
pub use observe::Observed;
