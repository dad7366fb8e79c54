//! Transposed 2-D convolution over NHWC images: GEMM then col2im, in chunks of images.
//!
//! With `W` viewed as `[C_in, kh·kw·C_out]`, the forward pass is `y = col2im(x·W) + b`, i.e. the
//! adjoint of a convolution of the output image. Derivative: with `D = im2col(G)` (`G = ∂L/∂y`),
//! `∂L/∂x = D·Wᵀ`, `∂L/∂W = xᵀ·D`, `∂L/∂b = Σ_pixels G`. In bf16 mode the backward products
//! unfold `D` straight into the AMX tiles instead of storing it ([`super::conv_bf16`]). With
//! 8–64 input channels and no padding, the f32 products run on the images directly instead
//! ([`super::conv_direct`]).

use super::conv2d::ConvParams;
use super::conv_bf16::{unfolded_times_weight_t, weight_grad};
use super::conv_direct::{conv_transpose2d_backward, scatter_images};
use super::conv_plumbing::{
    gradients, images_per_chunk, mask_by_output, output_with_bias, per_image, relu_in_place,
    scratch, worker_par,
};
use crate::compute::uses_tiles;
use crate::kernels::direct_conv;
use crate::kernels::gemm::{gemm, Trans};
use crate::kernels::im2col::{col2im_images, im2col, ConvGeom};
use crate::kernels::par_loop::split_items;
use crate::{Op, Tensor, Var};

/// ConvTranspose2d op: inputs `x [N, H, W, C_in]`, `w [C_in, k, k, C_out]`, optional `b [C_out]`;
/// output `[N, OH, OW, C_out]` with `OH = (H − 1)·stride − 2·pad + k + output_pad`.
pub struct ConvTranspose2dOp {
    /// Stride and padding.
    pub params: ConvParams,
    /// Extra rows/columns added at the bottom/right of the output (`< stride`).
    pub output_pad: usize,
    /// Applies `max(y, 0)` to each output image while it is in cache and masks the gradient by
    /// `y > 0` in backward.
    pub relu: bool,
}

impl ConvTranspose2dOp {
    fn geometry(&self, x: &Tensor, w: &Tensor) -> (usize, ConvGeom, usize, usize) {
        let (xd, wd) = (x.dims(), w.dims());
        let p = self.params;
        assert!(
            xd.len() == 4 && wd.len() == 4 && wd[1] == wd[2] && wd[0] == xd[3] && self.output_pad < p.stride.max(1),
            "op `conv_transpose2d`: input {xd:?} (NHWC) with weight {wd:?} ([C_in, k, k, C_out]), output_pad {}",
            self.output_pad
        );
        let k = wd[1];
        let size = |d: usize| (d - 1) * p.stride + k + self.output_pad - 2 * p.pad;
        // The output image is what a convolution with the same k, stride, pad would map back to x.
        let g = ConvGeom::new(size(xd[1]), size(xd[2]), wd[3], k, p.stride, p.pad);
        debug_assert_eq!((g.oh, g.ow), (xd[1], xd[2]));
        (xd[0], g, xd[3], wd[3])
    }
}

impl Op for ConvTranspose2dOp {
    fn name(&self) -> &'static str {
        "conv_transpose2d"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (n, g, c_in, c_out) = self.geometry(x[0], x[1]);
        let (pix_in, k, out_img, cpi) = (
            g.oh * g.ow,
            g.row_len(),
            g.h * g.w * c_out,
            g.cols_per_image(),
        );
        let mut y = output_with_bias("conv_transpose2d", n * out_img, x.get(2).copied(), c_out);
        let per = images_per_chunk(n, cpi);
        let (xd, wd) = (x[0].data(), x[1].data());
        split_items(n, per, &mut y, out_img, |range, y| {
            let bf16 = uses_tiles(per.min(range.len()) * pix_in, c_in, k);
            if !bf16 && direct_conv::applies(&g, c_in) {
                let xs = &xd[range.start * pix_in * c_in..range.end * pix_in * c_in];
                return scatter_images(xs, &g, wd, c_in, y, self.relu);
            }
            let par = worker_par(range.len(), n, 2 * n * pix_in * k * c_in);
            let mut cols = vec![0.0; per.min(range.len()) * cpi];
            for i0 in range.clone().step_by(per) {
                let m = per.min(range.end - i0);
                let rows = m * pix_in;
                let cols = &mut cols[..m * cpi];
                let xc = &xd[i0 * pix_in * c_in..][..rows * c_in];
                gemm(
                    cols,
                    xc,
                    Trans::No,
                    wd,
                    Trans::No,
                    rows,
                    c_in,
                    k,
                    false,
                    par,
                );
                let dst = &mut y[(i0 - range.start) * out_img..][..m * out_img];
                col2im_images(cols, &g, dst, |img| {
                    if self.relu {
                        relu_in_place(img);
                    }
                });
            }
        });
        Tensor::from_vec(y, [n, g.h, g.w, c_out])
    }
    fn backward(
        &self,
        x: &[&Tensor],
        y: &Tensor,
        gy: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let yd = y.data();
        let (n, g, c_in, c_out) = self.geometry(x[0], x[1]);
        let (pix_in, k, out_img, cpi) = (
            g.oh * g.ow,
            g.row_len(),
            g.h * g.w * c_out,
            g.cols_per_image(),
        );
        let (xd, wd, gd) = (x[0].data(), x[1].data(), gy.data());
        let mut gx = needs[0].then(|| vec![0.0; xd.len()]);
        let need_w = needs[1];
        let per = images_per_chunk(n, cpi);
        let (gx_buf, gx_per) = per_image(&mut gx, pix_in * c_in);
        // Each worker sums its own weight gradient; the sums are added in worker order.
        let partial_gw = split_items(n, per, gx_buf, gx_per, |range, gx| {
            let par = worker_par(range.len(), n, 2 * n * pix_in * k * c_in);
            let mut gw = need_w.then(|| vec![0.0; wd.len()]);
            let bf16 = uses_tiles(per.min(range.len()) * pix_in, k, c_in);
            if !bf16 && direct_conv::applies(&g, c_in) {
                let outs = range.start * out_img..range.end * out_img;
                let xs = &xd[range.start * pix_in * c_in..range.end * pix_in * c_in];
                let gx = (!gx.is_empty()).then_some(gx);
                let (y, g_out) = (&yd[outs.clone()], &gd[outs]);
                return conv_transpose2d_backward(
                    xs, &g, wd, c_in, y, g_out, self.relu, gx, need_w,
                );
            }
            if bf16 {
                // The unfolded gradient is generated twice (once per product) from the masked
                // output gradient of the chunk, instead of being stored.
                let mut masked = scratch(self.relu, per.min(range.len()) * out_img);
                for i0 in range.clone().step_by(per) {
                    let m = per.min(range.end - i0);
                    let rows = m * pix_in;
                    let off = i0 * out_img;
                    let g_imgs = if self.relu {
                        let dst = &mut masked[..m * out_img];
                        mask_by_output(dst, &gd[off..][..m * out_img], &yd[off..][..m * out_img]);
                        &*dst
                    } else {
                        &gd[off..][..m * out_img]
                    };
                    if !gx.is_empty() {
                        let dst = &mut gx[(i0 - range.start) * pix_in * c_in..][..rows * c_in];
                        unfolded_times_weight_t(dst, false, g_imgs, &g, wd, c_in, par.degree());
                    }
                    if let Some(gw) = gw.as_mut() {
                        let xc = &xd[i0 * pix_in * c_in..][..rows * c_in];
                        weight_grad(gw, i0 > range.start, xc, c_in, g_imgs, &g, par.degree());
                    }
                }
                return gw;
            }
            let mut cols = vec![0.0; per.min(range.len()) * cpi];
            let mut masked = scratch(self.relu, out_img);
            for i0 in range.clone().step_by(per) {
                let m = per.min(range.end - i0);
                let rows = m * pix_in;
                let cols = &mut cols[..m * cpi];
                for (i, c) in cols.chunks_exact_mut(cpi).enumerate() {
                    let off = (i0 + i) * out_img;
                    if self.relu {
                        mask_by_output(&mut masked, &gd[off..][..out_img], &yd[off..][..out_img]);
                        im2col(&masked, &g, c);
                    } else {
                        im2col(&gd[off..][..out_img], &g, c);
                    }
                }
                if !gx.is_empty() {
                    let dst = &mut gx[(i0 - range.start) * pix_in * c_in..][..rows * c_in];
                    gemm(
                        dst,
                        cols,
                        Trans::No,
                        wd,
                        Trans::Yes,
                        rows,
                        k,
                        c_in,
                        false,
                        par,
                    );
                }
                if let Some(gw) = gw.as_mut() {
                    let xc = &xd[i0 * pix_in * c_in..][..rows * c_in];
                    gemm(
                        gw,
                        xc,
                        Trans::Yes,
                        cols,
                        Trans::No,
                        c_in,
                        rows,
                        k,
                        i0 > range.start,
                        par,
                    );
                }
            }
            gw
        });
        gradients(x, needs, gx, partial_gw, gd, yd, c_out, self.relu)
    }
}

impl<'t> Var<'t> {
    /// Transposed convolution of NHWC `self` with `weight [C_in, k, k, C_out]` and optional
    /// `bias [C_out]`.
    ///
    /// # Panics
    /// If the shapes do not fit or `output_pad >= stride`.
    #[track_caller]
    pub fn conv_transpose2d(
        self,
        weight: Var<'t>,
        bias: Option<Var<'t>>,
        params: ConvParams,
        output_pad: usize,
    ) -> Var<'t> {
        let op = ConvTranspose2dOp {
            params,
            output_pad,
            relu: false,
        };
        self.apply_conv(op, weight, bias)
    }

    /// `relu(conv_transpose2d(..))` as one op.
    ///
    /// # Panics
    /// As [`Var::conv_transpose2d`].
    #[track_caller]
    pub fn conv_transpose2d_relu(
        self,
        weight: Var<'t>,
        bias: Option<Var<'t>>,
        params: ConvParams,
        output_pad: usize,
    ) -> Var<'t> {
        let op = ConvTranspose2dOp {
            params,
            output_pad,
            relu: true,
        };
        self.apply_conv(op, weight, bias)
    }
}

#[cfg(test)]
mod tests {
    use super::ConvParams;
    use crate::gradcheck::*;
    use crate::ops::conv_plumbing::assert_fused_relu_agrees;

    #[test]
    fn grad_strided_padded_and_output_padded() {
        for (shape, k, stride, pad, opad, c_out) in [
            ([2, 3, 2, 2], 3, 2, 1, 1, 3),
            ([1, 2, 2, 3], 4, 2, 0, 0, 2),
            ([2, 3, 3, 1], 2, 1, 0, 0, 2),
        ] {
            let x = rand_tensor(&shape, -1.0, 1.0, 1);
            let w = rand_tensor(&[shape[3], k, k, c_out], -0.5, 0.5, 2);
            let b = rand_tensor(&[c_out], -0.5, 0.5, 3);
            let p = ConvParams { stride, pad };
            assert_grads(&[x, w, b], |v| {
                v[0].conv_transpose2d(v[1], Some(v[2]), p, opad)
            });
        }
    }

    // 8 and 16 input channels without padding take the direct kernels (on a CPU with FMA),
    // with and without output padding, and with one output channel (the decoder's last layer).
    #[test]
    fn grad_direct_path() {
        for (shape, k, stride, opad, c_out) in [
            ([2, 3, 3, 8], 4, 2, 1, 3),
            ([1, 3, 2, 16], 3, 2, 0, 1),
            ([2, 2, 3, 8], 2, 1, 0, 8),
        ] {
            let x = rand_tensor(&shape, -1.0, 1.0, 21);
            let w = rand_tensor(&[shape[3], k, k, c_out], -0.5, 0.5, 22);
            let b = rand_tensor(&[c_out], -0.5, 0.5, 23);
            let p = ConvParams { stride, pad: 0 };
            assert_grads(&[x.clone(), w.clone(), b.clone()], |v| {
                v[0].conv_transpose2d(v[1], Some(v[2]), p, opad)
            });
            // The fused ReLU's mask: the same gradients as a separate ReLU.
            assert_fused_relu_agrees(
                [&x, &w, &b],
                |x, w, b| x.conv_transpose2d(w, Some(b), p, opad),
                |x, w, b| x.conv_transpose2d_relu(w, Some(b), p, opad),
            );
        }
    }

    #[test]
    fn fused_relu_matches_separate_relu() {
        let x = rand_tensor(&[2, 3, 4, 3], -1.0, 1.0, 7);
        let w = rand_tensor(&[3, 4, 4, 2], -0.5, 0.5, 8);
        let b = rand_tensor(&[2], -0.2, 0.2, 9);
        let p = ConvParams { stride: 2, pad: 1 };
        assert_fused_relu_agrees(
            [&x, &w, &b],
            |x, w, b| x.conv_transpose2d(w, Some(b), p, 1),
            |x, w, b| x.conv_transpose2d_relu(w, Some(b), p, 1),
        );
    }

    #[test]
    fn is_adjoint_of_conv2d() {
        // <conv_t(x; W), y> = <x, conv(y; W)> when both use the same weight tensor layout-swapped:
        // conv_t weight [C_in, k, k, C_out] equals conv weight [C_out', k, k, C_in'] with
        // C_out' = C_in and C_in' = C_out.
        let p = ConvParams { stride: 2, pad: 1 };
        let x = rand_tensor(&[2, 4, 5, 3], -1.0, 1.0, 4);
        let w = rand_tensor(&[3, 3, 3, 2], -1.0, 1.0, 5);
        let t = crate::tape();
        let yt = t
            .constant(x.clone())
            .conv_transpose2d(t.constant(w.clone()), None, p, 0)
            .value();
        let y = rand_tensor(yt.dims(), -1.0, 1.0, 6);
        let cx = t.constant(y.clone()).conv2d(t.constant(w), None, p).value();
        assert_eq!(cx.dims(), x.dims());
        let lhs: f64 = yt
            .data()
            .iter()
            .zip(y.data())
            .map(|(a, b)| (a * b) as f64)
            .sum();
        let rhs: f64 = x
            .data()
            .iter()
            .zip(cx.data())
            .map(|(a, b)| (a * b) as f64)
            .sum();
        // bf16 products round each operand to 2⁻⁸ relative: bound by the sums of magnitudes.
        let magnitude: f64 = yt
            .data()
            .iter()
            .zip(y.data())
            .map(|(a, b)| (a * b).abs() as f64)
            .sum::<f64>()
            + x.data()
                .iter()
                .zip(cx.data())
                .map(|(a, b)| (a * b).abs() as f64)
                .sum::<f64>();
        let tol = match crate::compute::active() {
            crate::Compute::Bf16 => 1e-3 + magnitude * 2f64.powi(-6),
            crate::Compute::F32 => 1e-3,
        };
        assert!((lhs - rhs).abs() < tol, "{lhs} vs {rhs}");
    }
}
