//! 2-D convolution over NHWC images by im2col + GEMM, processed in chunks of images so that the
//! unfolded columns stay cache-sized instead of materialising them for the whole batch.
//!
//! With `cols = im2col(x)` (`[N·OH·OW, kh·kw·C]`) and `W` viewed as `[C_out, kh·kw·C]`, the
//! forward pass is `y = cols·Wᵀ + b`. Derivative: `∂L/∂W = Gᵀ·cols`, `∂L/∂b = Σ_rows G`,
//! `∂L/∂x = col2im(G·W)` (col2im is the adjoint of im2col). In bf16 mode the products whose
//! operand is `cols` unfold the patches straight into the AMX tiles ([`super::conv_bf16`]). With
//! 8–64 output channels and no padding, the f32 products run on the images directly instead
//! ([`super::conv_direct`]).

use super::conv_bf16::{unfolded_times_weight_t, weight_grad};
use super::conv_direct::{conv2d_backward, gather_images};
use super::conv_plumbing::{
    gradients, images_per_chunk, mask_by_output, output_with_bias, per_image, relu_in_place,
    scratch, worker_par,
};
use crate::compute::uses_tiles;
use crate::kernels::direct_conv;
use crate::kernels::gemm::{gemm, Trans};
use crate::kernels::im2col::{col2im_images, im2col_images, ConvGeom};
use crate::kernels::par_loop::split_items;
use crate::{Op, Tensor, Var};

/// Stride and zero padding of a convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvParams {
    /// Stride in both directions.
    pub stride: usize,
    /// Zero padding on every side.
    pub pad: usize,
}

/// Conv2d op: inputs `x [N, H, W, C_in]`, `w [C_out, k, k, C_in]`, optional `b [C_out]`;
/// output `[N, OH, OW, C_out]` with `OH = (H + 2·pad − k)/stride + 1`.
pub struct Conv2dOp {
    /// Stride and padding.
    pub params: ConvParams,
    /// Applies `max(y, 0)` to the output chunk by chunk while it is in cache, and masks the
    /// gradient by `y > 0` in backward (saving two passes over a large activation).
    pub relu: bool,
}

fn geometry(x: &Tensor, w: &Tensor, p: ConvParams) -> (usize, ConvGeom, usize) {
    let (xd, wd) = (x.dims(), w.dims());
    assert!(
        xd.len() == 4 && wd.len() == 4 && wd[1] == wd[2] && wd[3] == xd[3],
        "op `conv2d`: input {xd:?} (NHWC) with weight {wd:?} ([C_out, k, k, C_in])"
    );
    (
        xd[0],
        ConvGeom::new(xd[1], xd[2], xd[3], wd[1], p.stride, p.pad),
        wd[0],
    )
}

impl Op for Conv2dOp {
    fn name(&self) -> &'static str {
        "conv2d"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (n, g, c_out) = geometry(x[0], x[1], self.params);
        let (pix, k, hwc, cpi) = (
            g.oh * g.ow,
            g.row_len(),
            g.h * g.w * g.c,
            g.cols_per_image(),
        );
        let mut y = output_with_bias("conv2d", n * pix * c_out, x.get(2).copied(), c_out);
        let per = images_per_chunk(n, cpi);
        let (xd, wd, has_bias) = (x[0].data(), x[1].data(), x.len() > 2);
        split_items(n, per, &mut y, pix * c_out, |range, y| {
            let par = worker_par(range.len(), n, 2 * n * pix * k * c_out);
            let bf16 = uses_tiles(per.min(range.len()) * pix, k, c_out);
            if !bf16 && direct_conv::applies(&g, c_out) {
                let images = &xd[range.start * hwc..range.end * hwc];
                return gather_images(images, &g, wd, c_out, y, self.relu);
            }
            let mut cols = scratch(!bf16, per.min(range.len()) * cpi);
            for i0 in range.clone().step_by(per) {
                let m = per.min(range.end - i0);
                let rows = m * pix;
                let out = &mut y[(i0 - range.start) * pix * c_out..][..rows * c_out];
                if bf16 {
                    let images = &xd[i0 * hwc..][..m * hwc];
                    unfolded_times_weight_t(out, has_bias, images, &g, wd, c_out, par.degree());
                } else {
                    let cols = &mut cols[..m * cpi];
                    im2col_images(&xd[i0 * hwc..][..m * hwc], &g, cols);
                    gemm(
                        out,
                        cols,
                        Trans::No,
                        wd,
                        Trans::Yes,
                        rows,
                        k,
                        c_out,
                        has_bias,
                        par,
                    );
                }
                if self.relu {
                    relu_in_place(out);
                }
            }
        });
        Tensor::from_vec(y, [n, g.oh, g.ow, c_out])
    }
    fn backward(
        &self,
        x: &[&Tensor],
        y: &Tensor,
        gy: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let yd = y.data();
        let (n, g, c_out) = geometry(x[0], x[1], self.params);
        let (pix, k, hwc, cpi) = (
            g.oh * g.ow,
            g.row_len(),
            g.h * g.w * g.c,
            g.cols_per_image(),
        );
        let (xd, wd, gd) = (x[0].data(), x[1].data(), gy.data());
        let mut gx = needs[0].then(|| vec![0.0; xd.len()]);
        let need_w = needs[1];
        let per = images_per_chunk(n, cpi);
        let (gx_buf, gx_per) = per_image(&mut gx, hwc);
        // Each worker sums its own weight gradient; the sums are added in worker order.
        let partial_gw = split_items(n, per, gx_buf, gx_per, |range, gx| {
            let par = worker_par(range.len(), n, 2 * n * pix * k * c_out);
            let mut gw = need_w.then(|| vec![0.0; wd.len()]);
            // In bf16 the weight gradient unfolds patches straight into the tiles; the input
            // gradient goes through the columns in both modes (folding the product's blocks
            // straight into the images measured slower).
            let bf16 = uses_tiles(per.min(range.len()) * pix, k, c_out);
            if !bf16 && direct_conv::applies(&g, c_out) {
                let outs = range.start * pix * c_out..range.end * pix * c_out;
                let images = &xd[range.start * hwc..range.end * hwc];
                let gx = (!gx.is_empty()).then_some(gx);
                let (y, g_out) = (&yd[outs.clone()], &gd[outs]);
                return conv2d_backward(images, &g, wd, c_out, y, g_out, self.relu, gx, need_w);
            }
            let needs_cols = !bf16 || !gx.is_empty();
            let mut cols = scratch(needs_cols, per.min(range.len()) * cpi);
            let mut masked = scratch(self.relu, per.min(range.len()) * pix * c_out);
            for i0 in range.clone().step_by(per) {
                let m = per.min(range.end - i0);
                let rows = m * pix;
                let cols = &mut cols[..if needs_cols { m * cpi } else { 0 }];
                let off = i0 * pix * c_out;
                let g_chunk = if self.relu {
                    let dst = &mut masked[..rows * c_out];
                    mask_by_output(dst, &gd[off..][..rows * c_out], &yd[off..][..rows * c_out]);
                    &*dst
                } else {
                    &gd[off..][..rows * c_out]
                };
                if let Some(gw) = gw.as_mut() {
                    let accumulate = i0 > range.start;
                    if bf16 {
                        let images = &xd[i0 * hwc..][..m * hwc];
                        weight_grad(gw, accumulate, g_chunk, c_out, images, &g, par.degree());
                    } else {
                        im2col_images(&xd[i0 * hwc..][..m * hwc], &g, cols);
                        gemm(
                            gw,
                            g_chunk,
                            Trans::Yes,
                            cols,
                            Trans::No,
                            c_out,
                            rows,
                            k,
                            accumulate,
                            par,
                        );
                    }
                }
                if !gx.is_empty() {
                    gemm(
                        cols,
                        g_chunk,
                        Trans::No,
                        wd,
                        Trans::No,
                        rows,
                        c_out,
                        k,
                        false,
                        par,
                    );
                    let dst = &mut gx[(i0 - range.start) * hwc..][..m * hwc];
                    col2im_images(cols, &g, dst, |_| {});
                }
            }
            gw
        });
        gradients(x, needs, gx, partial_gw, gd, yd, c_out, self.relu)
    }
}

impl<'t> Var<'t> {
    /// 2-D convolution of NHWC `self` with `weight [C_out, k, k, C_in]` and optional `bias [C_out]`.
    ///
    /// # Panics
    /// If the shapes do not fit (rank, channels, square kernel, kernel larger than the input).
    #[track_caller]
    pub fn conv2d(self, weight: Var<'t>, bias: Option<Var<'t>>, params: ConvParams) -> Var<'t> {
        let op = Conv2dOp {
            params,
            relu: false,
        };
        self.apply_conv(op, weight, bias)
    }

    /// `relu(conv2d(..))` as one op.
    ///
    /// # Panics
    /// As [`Var::conv2d`].
    #[track_caller]
    pub fn conv2d_relu(
        self,
        weight: Var<'t>,
        bias: Option<Var<'t>>,
        params: ConvParams,
    ) -> Var<'t> {
        self.apply_conv(Conv2dOp { params, relu: true }, weight, bias)
    }
}

#[cfg(test)]
mod tests {
    use super::ConvParams;
    use crate::gradcheck::*;
    use crate::ops::conv_plumbing::assert_fused_relu_agrees;

    #[test]
    fn grad_strided_and_padded() {
        for (shape, k, stride, pad, c_out) in [
            ([2, 5, 6, 2], 3, 2, 1, 3),
            ([1, 6, 6, 1], 4, 2, 0, 2),
            ([2, 4, 3, 3], 2, 1, 1, 1),
        ] {
            let x = rand_tensor(&shape, -1.0, 1.0, 1);
            let w = rand_tensor(&[c_out, k, k, shape[3]], -0.5, 0.5, 2);
            let b = rand_tensor(&[c_out], -0.5, 0.5, 3);
            let p = ConvParams { stride, pad };
            assert_grads(&[x, w, b], |v| v[0].conv2d(v[1], Some(v[2]), p));
        }
    }

    // 8 and 16 output channels without padding take the direct kernels (on a CPU with FMA).
    #[test]
    fn grad_direct_path() {
        for (shape, k, stride, c_out) in [([2, 7, 6, 2], 3, 2, 8), ([1, 5, 5, 8], 2, 1, 16)] {
            let x = rand_tensor(&shape, -1.0, 1.0, 11);
            let w = rand_tensor(&[c_out, k, k, shape[3]], -0.5, 0.5, 12);
            let b = rand_tensor(&[c_out], -0.5, 0.5, 13);
            let p = ConvParams { stride, pad: 0 };
            assert_grads(&[x.clone(), w.clone(), b.clone()], |v| {
                v[0].conv2d(v[1], Some(v[2]), p)
            });
            // The fused ReLU's mask: the same gradients as a separate ReLU.
            assert_fused_relu_agrees(
                [&x, &w, &b],
                |x, w, b| x.conv2d(w, Some(b), p),
                |x, w, b| x.conv2d_relu(w, Some(b), p),
            );
        }
    }

    #[test]
    fn fused_relu_matches_separate_relu() {
        let x = rand_tensor(&[3, 6, 5, 2], -1.0, 1.0, 7);
        let w = rand_tensor(&[4, 3, 3, 2], -0.5, 0.5, 8);
        let b = rand_tensor(&[4], -0.2, 0.2, 9);
        let p = ConvParams { stride: 2, pad: 1 };
        assert_fused_relu_agrees(
            [&x, &w, &b],
            |x, w, b| x.conv2d(w, Some(b), p),
            |x, w, b| x.conv2d_relu(w, Some(b), p),
        );
    }

    #[test]
    fn matches_direct_convolution_across_chunks() {
        // 40 images of 30x30x4 unfold to more than one chunk of CHUNK_VALUES.
        matches_definition(40, 30, 30, 4, 3, 2, 1, 3);
    }

    #[test]
    fn direct_kernels_match_the_definition() {
        // The `cpu` preset's first two encoder layers (8 and 16 output channels, no padding).
        matches_definition(6, 64, 64, 1, 4, 2, 0, 8);
        matches_definition(6, 31, 31, 8, 4, 2, 0, 16);
    }

    #[allow(clippy::too_many_arguments)]
    fn matches_definition(
        n: usize,
        h: usize,
        w: usize,
        c: usize,
        k: usize,
        s: usize,
        p: usize,
        co: usize,
    ) {
        let x = rand_tensor(&[n, h, w, c], -1.0, 1.0, 4);
        let wt = rand_tensor(&[co, k, k, c], -0.5, 0.5, 5);
        let t = crate::tape();
        let y = t
            .constant(x.clone())
            .conv2d(
                t.constant(wt.clone()),
                None,
                ConvParams { stride: s, pad: p },
            )
            .value();
        let (oh, ow) = ((h + 2 * p - k) / s + 1, (w + 2 * p - k) / s + 1);
        assert_eq!(y.dims(), &[n, oh, ow, co]);
        let (xd, wd) = (x.data(), wt.data());
        // bf16 products round each operand to 2⁻⁸ relative.
        let bf16_bound = match crate::compute::active() {
            crate::Compute::Bf16 => 2f32.powi(-7),
            crate::Compute::F32 => 0.0,
        };
        for img in [0, n / 2, n - 1] {
            for oy in 0..oh {
                for ox in 0..ow {
                    for o in 0..co {
                        let (mut acc, mut abs) = (0.0f32, 0.0f32);
                        for ky in 0..k {
                            for kx in 0..k {
                                let (iy, ix) = (
                                    (oy * s + ky) as isize - p as isize,
                                    (ox * s + kx) as isize - p as isize,
                                );
                                if iy < 0 || ix < 0 || iy >= h as isize || ix >= w as isize {
                                    continue;
                                }
                                for ci in 0..c {
                                    let v = xd
                                        [((img * h + iy as usize) * w + ix as usize) * c + ci]
                                        * wd[((o * k + ky) * k + kx) * c + ci];
                                    acc += v;
                                    abs += v.abs();
                                }
                            }
                        }
                        let got = y.data()[((img * oh + oy) * ow + ox) * co + o];
                        assert!(
                            (got - acc).abs() < 1e-4 + bf16_bound * abs,
                            "img {img} ({oy},{ox},{o}): {got} vs {acc}"
                        );
                    }
                }
            }
        }
    }
}
