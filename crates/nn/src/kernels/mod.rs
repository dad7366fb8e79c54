//! Raw kernels on slices, shared by the ops: GEMM on faer, im2col/col2im, deterministic parallel
//! loops.

pub mod gemm;
pub mod im2col;
pub mod par_loop;
