//! DreamerV1's recurrent state-space model (RSSM), generic over the recurrent cell
//! ([`ls3c::CellKind`]: `"gru"` or `"ls3c"`) and the prior/posterior divergence
//! ([`divergence::DivergenceKind`]: `"kl"`, `"hellinger"`, `"dcd"`, `"w2_squared"`), both chosen
//! by [`RssmConfig`].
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
//! Latents are diagonal Gaussians ([`LatentKind::Gaussian`]); [`LatentKind`], [`Latent`] and
//! [`State`] are the places where DreamerV2/V3's categorical latents will join.

mod config;
mod imagine;
mod model;
mod observe;

pub use config::{LatentKind, RssmConfig};
pub use model::{param_table, Latent, Rssm, State};
pub use observe::Observed;
