//! A small, fast CPU compute core for the project's learners: f32 tensors, reverse-mode autodiff on
//! a per-step tape, layers, distributions, Adam and safetensors checkpoints, with matrix products
//! on faer's f32 GEMM or, in [`Compute::Bf16`] mode, on the CPU's AMX tiles.
//!
//! ```
//! use nn::{ParamStore, Tape, Tensor, layers::LinearConfig, optim::{Adam, AdamConfig}};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut store = ParamStore::new();
//! let lin = LinearConfig::new(3, 1).init(&mut store, "lin", &mut rng);
//! let mut opt = Adam::new(store.ids(), AdamConfig { lr: 1e-2, ..AdamConfig::default() });
//! let x = Tensor::from_vec(vec![1.0, 2.0, 3.0], [1, 3]);
//! let mut last = f32::INFINITY;
//! for _ in 0..50 {
//!     let grads = {
//!         let tape = Tape::new(&store);
//!         let y = lin.forward(tape.constant(x.clone()));
//!         let loss = (y - 4.0).square().mean();
//!         last = loss.item();
//!         tape.backward(loss).unwrap()
//!     };
//!     opt.step(&mut store, &grads);
//! }
//! assert!(last < 1.0);
//! ```
//!
//! Conventions: images are NHWC; `Linear` weights are `[out, in]` (as PyTorch), conv weights
//! `[C_out, k, k, C_in]`, transposed-conv weights `[C_in, k, k, C_out]`. Shape errors panic with the
//! op name and shapes (see [`error`]).

pub mod checkpoint;
pub mod compute;
pub mod dist;
pub mod error;
mod grad_part;
pub mod gradcheck;
mod grads;
pub mod kernels;
pub mod layers;
mod memory;
pub mod ops;
pub mod optim;
#[cfg(test)]
mod panic_message;
mod params;
pub mod stats;
mod subnormals;
mod tape;
mod tensor;
pub mod threads;

pub use compute::{set_compute, Compute};
pub use error::{NnError, Result};
pub use grad_part::GradPart;
pub use grads::Grads;
pub use memory::reuse_freed_memory;
pub use ops::concat::concat;
pub use ops::concat_rows::concat_rows;
pub use ops::conv2d::ConvParams;
pub use ops::straight_through::straight_through;
pub use params::{ParamId, ParamStore};
pub use subnormals::{flush_subnormals, flushed_on_this_thread};
pub use tape::{tape, Op, OpTime, Tape, Var};
pub use tensor::{standard_normal, Shape, Tensor, MAX_RANK};
