//! Raw kernels on slices, shared by the ops: GEMM on faer, im2col/col2im, deterministic parallel
//! loops, run-time selection of the vector width, and the vector-state reset that keeps scalar code fast after a GEMM.

pub mod column_sums;
pub mod gemm;
pub mod im2col;
pub mod par_loop;
pub mod simd;
pub mod vzeroupper;
