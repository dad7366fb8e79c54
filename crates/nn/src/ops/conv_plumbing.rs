//! What the convolution and the transposed convolution share around their products: chunking the
//! batch, the bias-initialised output, the per-worker parallelism, the fused ReLU and its
//! gradient mask, the input-gradient buffer, summing the workers' weight gradients and returning
//! the gradients, and applying the op to optional bias inputs.
//!
//! Every helper does exactly what both ops did inline, in the same order, so no number changes.

use faer::Par;

use crate::kernels::column_sums::column_sums;
use crate::kernels::simd::widest;
use crate::threads::par_for;
use crate::{Op, Tensor, Var};

/// Target size (values) of one chunk of unfolded columns.
pub(crate) const CHUNK_VALUES: usize = 1 << 20;

/// How many of `n` images to unfold at a time: at most [`CHUNK_VALUES`] values of columns, and
/// a number of chunks that the threads share evenly (512 images of 3,200 values would otherwise
/// be chunks of 327 and 185 images, one thread idle for a third of the time).
pub(crate) fn images_per_chunk(n: usize, values_per_image: usize) -> usize {
    let most = (CHUNK_VALUES / values_per_image.max(1)).max(1);
    let workers = crate::threads::threads().max(1);
    let chunks = n.div_ceil(most).next_multiple_of(workers);
    n.div_ceil(chunks.max(1)).clamp(1, most)
}

/// The parallelism of the products of a worker that holds `items` of the `n` images: a worker
/// with the whole batch (one thread) lets them use the pool for `flops` of work; a worker with
/// a share runs them sequentially, the workers being the parallelism.
pub(crate) fn worker_par(items: usize, n: usize, flops: usize) -> Par {
    if items == n {
        par_for(flops)
    } else {
        Par::Seq
    }
}

/// `len` zeros for a buffer that is used, none for one that is not (nothing allocated).
pub(crate) fn scratch(used: bool, len: usize) -> Vec<f32> {
    vec![0.0; if used { len } else { 0 }]
}

/// The output `[…, c_out]` of `len` values, each pixel set to the bias `b` when the op has one
/// (the products and col2im then add onto it).
///
/// # Panics
/// If the bias does not hold `c_out` values.
pub(crate) fn output_with_bias(op: &str, len: usize, b: Option<&Tensor>, c_out: usize) -> Vec<f32> {
    let Some(b) = b else {
        return vec![0.0; len];
    };
    assert_eq!(
        b.numel(),
        c_out,
        "op `{op}`: bias {:?} for {c_out} output channels",
        b.shape()
    );
    // The bias, then the filled prefix copied onto the rest in doubling runs: a few long copies
    // instead of one short `memcpy` call per pixel (two million of them for a one-channel
    // 64×64 decoder output of 512 images).
    let mut y = vec![0.0; len];
    if len == 0 {
        return y;
    }
    y[..c_out].copy_from_slice(b.data());
    let mut filled = c_out;
    while filled < len {
        let n = filled.min(len - filled);
        y.copy_within(..n, filled);
        filled += n;
    }
    y
}

/// `max(v, 0)` in place.
pub(crate) fn relu_in_place(v: &mut [f32]) {
    widest(
        #[inline(always)]
        || v.iter_mut().for_each(|x| *x = x.max(0.0)),
    );
}

/// `g ⊙ [y > 0]` into `dst`.
pub(crate) fn mask_by_output(dst: &mut [f32], g: &[f32], y: &[f32]) {
    widest(
        #[inline(always)]
        || {
            for ((d, &g), &y) in dst.iter_mut().zip(g).zip(y) {
                *d = if y > 0.0 { g } else { 0.0 };
            }
        },
    );
}

/// Column sums of `g ⊙ [y > 0]` (or of `g` without the mask).
pub(crate) fn bias_grad(g: &[f32], y: &[f32], width: usize, relu: bool) -> Vec<f32> {
    column_sums(g, relu.then_some(y), width)
}

/// The input gradient's buffer as `split_items` takes it: the values and their count per image,
/// or an empty slice when the input needs no gradient.
pub(crate) fn per_image(gx: &mut Option<Vec<f32>>, per_image: usize) -> (&mut [f32], usize) {
    match gx.as_mut() {
        Some(v) => (v.as_mut_slice(), per_image),
        None => (&mut [], 0),
    }
}

/// Adds per-worker partial sums in order.
pub(crate) fn reduce_partials(parts: Vec<Option<Vec<f32>>>) -> Option<Vec<f32>> {
    let mut it = parts.into_iter().flatten();
    let mut acc = it.next()?;
    for p in it {
        acc.iter_mut().zip(&p).for_each(|(a, b)| *a += b);
    }
    Some(acc)
}

/// The gradients of a convolution op in input order: `x`, `w` (the workers' partial sums added
/// in worker order) and, when the op has a bias input, `b` (the column sums of the output
/// gradient `gy`, masked by the output `y` after a fused ReLU).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gradients(
    x: &[&Tensor],
    needs: &[bool],
    gx: Option<Vec<f32>>,
    partial_gw: Vec<Option<Vec<f32>>>,
    gy: &[f32],
    y: &[f32],
    c_out: usize,
    relu: bool,
) -> Vec<Option<Tensor>> {
    let gw = reduce_partials(partial_gw);
    let mut out = vec![
        gx.map(|v| Tensor::from_vec(v, x[0].shape())),
        gw.map(|v| Tensor::from_vec(v, x[1].shape())),
    ];
    if x.len() > 2 {
        out.push(needs[2].then(|| Tensor::from_vec(bias_grad(gy, y, c_out, relu), x[2].shape())));
    }
    out
}

impl<'t> Var<'t> {
    /// Applies the convolution `op` to `self`, `weight` and, if given, `bias`.
    #[track_caller]
    pub(crate) fn apply_conv(self, op: impl Op, weight: Var<'t>, bias: Option<Var<'t>>) -> Var<'t> {
        match bias {
            Some(b) => self.apply(op, &[weight, b]),
            None => self.apply(op, &[weight]),
        }
    }
}

/// Asserts that a fused-ReLU convolution (`fused`) gives the output and the gradients of the
/// plain one followed by a separate ReLU (`plain`), on inputs where the ReLU cuts some outputs
/// and keeps others.
#[cfg(test)]
pub(crate) fn assert_fused_relu_agrees(
    [x, w, b]: [&Tensor; 3],
    plain: impl for<'t> Fn(Var<'t>, Var<'t>, Var<'t>) -> Var<'t>,
    fused: impl for<'t> Fn(Var<'t>, Var<'t>, Var<'t>) -> Var<'t>,
) {
    let run = |is_fused: bool| {
        let t = crate::tape();
        let (xv, wv, bv) = (t.leaf(x.clone()), t.leaf(w.clone()), t.leaf(b.clone()));
        let y = if is_fused {
            fused(xv, wv, bv)
        } else {
            plain(xv, wv, bv).relu()
        };
        let yv = y.value();
        let g = t.backward(y.square().sum()).unwrap();
        (yv, [xv, wv, bv].map(|v| g.wrt(v).unwrap().clone()))
    };
    let ((y1, g1), (y2, g2)) = (run(true), run(false));
    assert!(y1.max_abs_diff(&y2) < 1e-6);
    assert!(y1.data().contains(&0.0) && y1.data().iter().any(|&v| v > 0.0));
    for (a, b) in g1.iter().zip(&g2) {
        assert!(a.max_abs_diff(b) < 1e-5);
    }
}
