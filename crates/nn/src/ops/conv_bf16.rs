//! The convolutions' products whose operand is the column matrix `im2col(x)`, in bf16 on AMX
//! tiles without storing it: the patches are unfolded straight into the tile packing, a block
//! of rows at a time ([`crate::kernels::gemm_bf16::Source::Rows`]). The f32 path keeps
//! im2col + GEMM.
//!
//! Products whose result is a column matrix (the convolution's input gradient, the transposed
//! convolution's forward pass) still go through the columns and col2im: folding each finished
//! 32×32 block straight into the images was implemented and measured slower (docs/nn.md).
//!
//! Each function is one product of a chunk of images, named by what it is in the convolution
//! (`y = im2col(x)·Wᵀ`, `∂W = Gᵀ·im2col(x)`); the transposed convolution's backward pass uses
//! the same two with its operands swapped.

use crate::kernels::gemm::Trans;
use crate::kernels::gemm_bf16::{product, Source};
use crate::kernels::im2col::{im2col_rows, ConvGeom};

/// `out (rows×n) (+)= im2col(images)·op(W)` with `W` stored `[n, kh·kw·c]` (`Trans::Yes`: the
/// convolution's forward pass, the transposed convolution's input gradient).
pub(crate) fn unfolded_times_weight_t(
    out: &mut [f32],
    accumulate: bool,
    images: &[f32],
    g: &ConvGeom,
    w: &[f32],
    n: usize,
    threads: usize,
) {
    let (rows, k) = (out.len() / n, g.row_len());
    let fill = |first: usize, rows_out: &mut [f32]| im2col_rows(images, g, first, rows_out);
    // SAFETY: `compute::uses_tiles` (the callers' condition) implies AMX; the generator fills the rows asked
    // for; `out` is rows × n and `w` is n × k.
    unsafe {
        product(
            out,
            accumulate,
            Source::Rows(&fill),
            Source::Matrix(w, Trans::Yes),
            rows,
            k,
            n,
            threads,
        )
    };
}

/// `gw (m×kh·kw·c) (+)= aᵀ·im2col(images)` with `a` stored `[rows, m]`: the weight gradient of
/// both convolutions (`a` is the output gradient of the convolution, the input of the
/// transposed one).
pub(crate) fn weight_grad(
    gw: &mut [f32],
    accumulate: bool,
    a: &[f32],
    m: usize,
    images: &[f32],
    g: &ConvGeom,
    threads: usize,
) {
    let (rows, k) = (a.len() / m, g.row_len());
    let fill = |first: usize, rows_out: &mut [f32]| im2col_rows(images, g, first, rows_out);
    // SAFETY: as above; `gw` is m × k, `a` is rows × m.
    unsafe {
        product(
            gw,
            accumulate,
            Source::Matrix(a, Trans::Yes),
            Source::Rows(&fill),
            m,
            rows,
            k,
            threads,
        )
    };
}
