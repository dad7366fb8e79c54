//! The row-major matrix products of a dense layer `y = x·Wᵀ` (`W` stored `[out, in]`) and its
//! input gradient, on `nn`'s faer GEMM (the weight gradient `Gᵀ·x` is left to the tape, see
//! [`nn::GradPart::Outer`]).

use nn::kernels::gemm::gemm;
pub(crate) use nn::kernels::gemm::Trans;
use nn::threads::par_for;

/// `y [rows, out] (+)= x [rows, in] · Wᵀ`, with `W` stored `[out, in]` (`tw = Trans::Yes`) or its
/// transpose stored `[in, out]` (`tw = Trans::No`).
pub(crate) fn xwt(
    y: &mut [f32],
    x: &[f32],
    w: &[f32],
    tw: Trans,
    rows: usize,
    d_in: usize,
    d_out: usize,
) {
    let par = par_for(2 * rows * d_in * d_out);
    gemm(y, x, Trans::No, w, tw, rows, d_in, d_out, true, par);
}

/// `gx [rows, in] (+)= G [rows, out] · W`: the gradient with respect to `x`.
pub(crate) fn gw(gx: &mut [f32], g: &[f32], w: &[f32], rows: usize, d_in: usize, d_out: usize) {
    let par = par_for(2 * rows * d_in * d_out);
    gemm(gx, g, Trans::No, w, Trans::No, rows, d_out, d_in, true, par);
}

/// A `[rows, n]` matrix whose every row is `b`.
pub(crate) fn rows_of(b: &[f32], rows: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows * b.len());
    for _ in 0..rows {
        out.extend_from_slice(b);
    }
    out
}
