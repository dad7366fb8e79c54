//! The convolutions' few-channel path: a worker's images through the direct kernels of
//! [`crate::kernels::direct_conv`], image by image, with the ReLU and its gradient mask applied
//! to each image while it is in cache.
//!
//! Both ops are written in the view of a convolution `x [h, w, c] → y [oh, ow, c_o]` with weight
//! `[c_o, kh, kw, c]`: for `conv2d` that is the op itself; a transposed convolution is the
//! adjoint of the convolution of its output image, so its forward pass is that convolution's
//! input gradient ([`scatter_images`]), its input gradient that convolution's forward pass
//! ([`gather_images`]), and its weight gradient the same [`correlate_images`] with the roles of
//! the two images swapped.

use super::conv_plumbing::{mask_by_output, relu_in_place};
use crate::kernels::direct_conv::{correlate, gather, tap_offsets, transpose_weight, Scatter};
use crate::kernels::im2col::ConvGeom;

/// `y_i += conv(x_i)` for consecutive images `x` (`h·w·c` values each) into `y` (`oh·ow·c_o`
/// each), then `max(·, 0)` of each finished image when `relu`.
pub(crate) fn gather_images(
    x: &[f32],
    g: &ConvGeom,
    w: &[f32],
    c_o: usize,
    y: &mut [f32],
    relu: bool,
) {
    let (wt, offs) = (transpose_weight(w, c_o), tap_offsets(g));
    let out = g.oh * g.ow * c_o;
    for (x, y) in x.chunks_exact(g.h * g.w * g.c).zip(y.chunks_exact_mut(out)) {
        gather(x, g, &wt, c_o, &offs, y);
        if relu {
            relu_in_place(y);
        }
    }
}

/// `x_i += convᵀ(gy_i)` for consecutive output gradients `gy` (`oh·ow·c_o` each) into images
/// `x` (`h·w·c` each), then `max(·, 0)` of each finished image when `relu`.
pub(crate) fn scatter_images(
    gy: &[f32],
    g: &ConvGeom,
    w: &[f32],
    c_o: usize,
    x: &mut [f32],
    relu: bool,
) {
    let scatter = Scatter::new(w, g, c_o);
    let out = g.oh * g.ow * c_o;
    for (gy, x) in gy
        .chunks_exact(out)
        .zip(x.chunks_exact_mut(g.h * g.w * g.c))
    {
        scatter.add(gy, x);
        if relu {
            relu_in_place(x);
        }
    }
}

/// The backward pass of `conv2d` over a worker's images `x` (`h·w·c` values each) with output
/// `y` and its gradient `gy` (`oh·ow·c_o` each, masked by `y > 0` when `relu`): the input
/// gradient added into `gx` (when given) and the weight gradient `[c_o, kh·kw·c]` (when asked).
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv2d_backward(
    x: &[f32],
    g: &ConvGeom,
    w: &[f32],
    c_o: usize,
    y: &[f32],
    gy: &[f32],
    relu: bool,
    mut gx: Option<&mut [f32]>,
    need_w: bool,
) -> Option<Vec<f32>> {
    let (hwc, out) = (g.h * g.w * g.c, g.oh * g.ow * c_o);
    let offs = tap_offsets(g);
    let scatter = gx.is_some().then(|| Scatter::new(w, g, c_o));
    let mut gwt = need_w.then(|| vec![0.0; offs.len() * c_o]);
    for_each_masked(gy, y, out, relu, |i, gy| {
        let xi = &x[i * hwc..][..hwc];
        if let Some(gwt) = gwt.as_mut() {
            correlate(xi, g, gy, c_o, &offs, gwt);
        }
        if let (Some(gx), Some(scatter)) = (gx.as_mut(), scatter.as_ref()) {
            scatter.add(gy, &mut gx[i * hwc..][..hwc]);
        }
    });
    gwt.map(|t| transpose_weight(&t, offs.len()))
}

/// The backward pass of `conv_transpose2d` over a worker's inputs `x` (`oh·ow·c_o` values each,
/// the view's output side) with output `y` and its gradient `gy` (`h·w·c` each, masked by
/// `y > 0` when `relu`): the input gradient written into `gx` (when given; it starts at zero)
/// and the weight gradient `[c_o, kh·kw·c]` (when asked).
#[allow(clippy::too_many_arguments)]
pub(crate) fn conv_transpose2d_backward(
    x: &[f32],
    g: &ConvGeom,
    w: &[f32],
    c_o: usize,
    y: &[f32],
    gy: &[f32],
    relu: bool,
    mut gx: Option<&mut [f32]>,
    need_w: bool,
) -> Option<Vec<f32>> {
    let (hwc, out) = (g.h * g.w * g.c, g.oh * g.ow * c_o);
    let offs = tap_offsets(g);
    let wt = gx.is_some().then(|| transpose_weight(w, c_o));
    let mut gwt = need_w.then(|| vec![0.0; offs.len() * c_o]);
    for_each_masked(gy, y, hwc, relu, |i, gy| {
        if let Some(gwt) = gwt.as_mut() {
            correlate(gy, g, &x[i * out..][..out], c_o, &offs, gwt);
        }
        if let (Some(gx), Some(wt)) = (gx.as_mut(), wt.as_ref()) {
            gather(gy, g, wt, c_o, &offs, &mut gx[i * out..][..out]);
        }
    });
    gwt.map(|t| transpose_weight(&t, offs.len()))
}

/// `f(i, gy_i)` for each image's output gradient `gy_i` (`len` values), masked by its output
/// `y_i > 0` first when `relu` (into one image-sized buffer).
fn for_each_masked(
    gy: &[f32],
    y: &[f32],
    len: usize,
    relu: bool,
    mut f: impl FnMut(usize, &[f32]),
) {
    let mut masked = vec![0.0; if relu { len } else { 0 }];
    for (i, (gy, y)) in gy.chunks_exact(len).zip(y.chunks_exact(len)).enumerate() {
        if relu {
            mask_by_output(&mut masked, gy, y);
            f(i, &masked);
        } else {
            f(i, gy);
        }
    }
}
