//! Raw kernels on slices, shared by the ops: GEMM on faer and on AMX tiles (bf16), im2col/col2im, deterministic parallel
//! loops, run-time selection of the vector width, and the vector-state reset that keeps scalar code fast after a GEMM.

pub mod amx;
mod bf16_pack;
pub mod column_sums;
pub mod direct_conv;
pub mod gemm;
pub(crate) mod gemm_bf16;
pub mod im2col;
pub mod par_loop;
pub mod row_sums;
pub mod simd;
#[cfg(test)]
mod test_support;
pub mod vzeroupper;
