//! The row-major matrix products of a dense layer `y = x·Wᵀ` (`W` stored `[out, in]`) and its
//! input gradient, on `nn`'s faer GEMM (the weight gradient `Gᵀ·x` is left to the tape, see
//! [`nn::GradPart::Outer`]).

use nn::kernels::gemm::{gemm, Trans};
use nn::threads::par_for;

/// `y [rows, out] (+)= x [rows, in] · Wᵀ`.
pub(crate) fn xwt(y: &mut [f32], x: &[f32], w: &[f32], rows: usize, d_in: usize, d_out: usize) {
    let par = par_for(2 * rows * d_in * d_out);
    gemm(y, x, Trans::No, w, Trans::Yes, rows, d_in, d_out, true, par);
}

/// `y [rows, out] (+)= x [rows, in] · Wt` with `Wt = Wᵀ` stored `[in, out]`.
pub(crate) fn xw(y: &mut [f32], x: &[f32], wt: &[f32], rows: usize, d_in: usize, d_out: usize) {
    let par = par_for(2 * rows * d_in * d_out);
    gemm(y, x, Trans::No, wt, Trans::No, rows, d_in, d_out, true, par);
}

/// `gx [rows, in] (+)= G [rows, out] · W`: the gradient with respect to `x`.
pub(crate) fn gw(gx: &mut [f32], g: &[f32], w: &[f32], rows: usize, d_in: usize, d_out: usize) {
    let par = par_for(2 * rows * d_in * d_out);
    gemm(gx, g, Trans::No, w, Trans::No, rows, d_out, d_in, true, par);
}

/// Column sums of a `[rows, n]` matrix: the gradient of a broadcast bias.
pub(crate) fn col_sums(g: &[f32], n: usize) -> Vec<f32> {
    let mut out = vec![0.0; n];
    for row in g.chunks_exact(n) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
    out
}

/// A `[rows, n]` matrix whose every row is `b`.
pub(crate) fn rows_of(b: &[f32], rows: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows * b.len());
    for _ in 0..rows {
        out.extend_from_slice(b);
    }
    out
}
