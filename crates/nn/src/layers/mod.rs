//! Layers as config + module pairs: a documented `XConfig` whose `init` registers parameters in a
//! [`crate::ParamStore`] and returns the module, whose `forward` maps [`crate::Var`]s.

mod activation;
mod conv2d;
mod conv_transpose2d;
mod gru;
pub mod init;
mod layer_norm;
mod linear;
mod mlp;

pub use activation::Activation;
pub use conv2d::{Conv2d, Conv2dConfig};
pub use conv_transpose2d::{ConvTranspose2d, ConvTranspose2dConfig};
pub use gru::{GruCell, GruCellConfig};
pub use init::Init;
pub use layer_norm::{LayerNorm, LayerNormConfig};
pub use linear::{Linear, LinearConfig};
pub use mlp::{Mlp, MlpConfig};
