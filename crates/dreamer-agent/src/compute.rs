//! The `train.compute` config key: the arithmetic of the agent's matrix products.

use serde::{Deserialize, Serialize};

/// Which arithmetic the matrix products use (see [`nn::compute`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ComputeChoice {
    /// bf16 products on AMX tiles where the CPU and kernel have them, else f32.
    #[default]
    Auto,
    /// f32 throughout.
    F32,
    /// bf16 products with f32 accumulation (falls back to f32, with a notice, without AMX).
    Bf16,
}

impl ComputeChoice {
    /// The mode this choice runs in on this machine.
    pub fn resolve(self) -> nn::Compute {
        match self {
            ComputeChoice::F32 => nn::Compute::F32,
            ComputeChoice::Bf16 => nn::Compute::Bf16,
            ComputeChoice::Auto if nn::kernels::amx::available() => nn::Compute::Bf16,
            ComputeChoice::Auto => nn::Compute::F32,
        }
    }
}
