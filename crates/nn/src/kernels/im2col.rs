//! im2col / col2im for NHWC images.
//!
//! A column row holds one output pixel's receptive field in `(ky, kx, c)` order, which matches the
//! `[c_out, kh, kw, c_in]` weight layout of [`crate::layers::Conv2d`], so convolution is one GEMM.

use super::simd::widest;

/// Geometry of a 2-D convolution over NHWC images.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvGeom {
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
    /// Input channels (of the image that is unfolded).
    pub c: usize,
    /// Kernel height.
    pub kh: usize,
    /// Kernel width.
    pub kw: usize,
    /// Stride.
    pub stride: usize,
    /// Zero padding on each side.
    pub pad: usize,
    /// Output height.
    pub oh: usize,
    /// Output width.
    pub ow: usize,
}

impl ConvGeom {
    /// Geometry of a convolution with output size `(h + 2p - k) / s + 1`.
    ///
    /// # Panics
    /// If the kernel does not fit the padded input or the stride is zero.
    #[track_caller]
    pub fn new(h: usize, w: usize, c: usize, k: usize, stride: usize, pad: usize) -> Self {
        assert!(stride > 0, "conv: stride must be positive");
        assert!(
            h + 2 * pad >= k && w + 2 * pad >= k,
            "conv: kernel {k} larger than padded input {h}x{w} (pad {pad})"
        );
        ConvGeom {
            h,
            w,
            c,
            kh: k,
            kw: k,
            stride,
            pad,
            oh: (h + 2 * pad - k) / stride + 1,
            ow: (w + 2 * pad - k) / stride + 1,
        }
    }

    /// Length of one column row: `kh·kw·c`.
    pub fn row_len(&self) -> usize {
        self.kh * self.kw * self.c
    }

    /// Values in the columns of one image.
    pub fn cols_per_image(&self) -> usize {
        self.oh * self.ow * self.row_len()
    }
}

/// Unfolds one image (`h·w·c` values) into `oh·ow` rows of `kh·kw·c`.
pub fn im2col(img: &[f32], g: &ConvGeom, cols: &mut [f32]) {
    widest(
        #[inline(always)]
        || im2col_body(img, g, cols),
    );
}

#[inline(always)]
fn im2col_body(img: &[f32], g: &ConvGeom, cols: &mut [f32]) {
    let rl = g.row_len();
    for oy in 0..g.oh {
        for ox in 0..g.ow {
            im2col_pixel(img, g, oy, ox, &mut cols[(oy * g.ow + ox) * rl..][..rl]);
        }
    }
}

/// Unfolds consecutive images (`h·w·c` values each) into their columns, image after image, as
/// many images as `cols` holds columns for.
pub fn im2col_images(images: &[f32], g: &ConvGeom, cols: &mut [f32]) {
    let hwc = g.h * g.w * g.c;
    for (i, c) in cols.chunks_exact_mut(g.cols_per_image()).enumerate() {
        im2col(&images[i * hwc..][..hwc], g, c);
    }
}

/// Rows `first..` of the columns of consecutive images (`h·w·c` values each), as many rows as
/// `out` holds: the rows of the product that the bf16 convolutions generate on demand.
pub fn im2col_rows(images: &[f32], g: &ConvGeom, first: usize, out: &mut [f32]) {
    widest(
        #[inline(always)]
        || {
            let (rl, pix, hwc) = (g.row_len(), g.oh * g.ow, g.h * g.w * g.c);
            for (i, row) in out.chunks_exact_mut(rl).enumerate() {
                let (img, p) = ((first + i) / pix, (first + i) % pix);
                im2col_pixel(&images[img * hwc..][..hwc], g, p / g.ow, p % g.ow, row);
            }
        },
    );
}

/// The receptive field of output pixel `(oy, ox)`, `kh·kw·c` values, zeros outside the image.
#[inline(always)]
fn im2col_pixel(img: &[f32], g: &ConvGeom, oy: usize, ox: usize, row: &mut [f32]) {
    let (c, run) = (g.c, g.kw * g.c);
    for ky in 0..g.kh {
        let iy = (oy * g.stride + ky) as isize - g.pad as isize;
        let dst = &mut row[ky * run..][..run];
        if iy < 0 || iy >= g.h as isize {
            dst.fill(0.0);
            continue;
        }
        let ix0 = (ox * g.stride) as isize - g.pad as isize;
        if ix0 >= 0 && ix0 as usize + g.kw <= g.w {
            // The whole kernel row is inside the image: one contiguous run.
            let src = (iy as usize * g.w + ix0 as usize) * c;
            copy_run(dst, &img[src..src + run]);
        } else {
            for kx in 0..g.kw {
                let ix = ix0 + kx as isize;
                let d = &mut dst[kx * c..][..c];
                if ix < 0 || ix >= g.w as isize {
                    d.fill(0.0);
                } else {
                    let src = (iy as usize * g.w + ix as usize) * c;
                    copy_run(d, &img[src..src + c]);
                }
            }
        }
    }
}

/// `dst.copy_from_slice(src)`, with the short runs of few-channel images (a 4-tap row of a
/// one-channel image is 16 bytes) copied inline instead of by a `memcpy` call each.
#[inline(always)]
fn copy_run(dst: &mut [f32], src: &[f32]) {
    match dst.len() {
        1 => dst[0] = src[0],
        4 => dst[..4].copy_from_slice(&src[..4]),
        8 => dst[..8].copy_from_slice(&src[..8]),
        16 => dst[..16].copy_from_slice(&src[..16]),
        _ => dst.copy_from_slice(src),
    }
}

/// Folds rows back, adding each into its place of `img` (which the caller zeroes or pre-fills).
pub fn col2im(cols: &[f32], g: &ConvGeom, img: &mut [f32]) {
    widest(
        #[inline(always)]
        || col2im_body(cols, g, img),
    );
}

/// Folds the columns of consecutive images back into them (`h·w·c` values each, as many as
/// `images` holds), calling `then` on each image as soon as it is complete, while it is in
/// cache.
pub fn col2im_images(
    cols: &[f32],
    g: &ConvGeom,
    images: &mut [f32],
    mut then: impl FnMut(&mut [f32]),
) {
    let cpi = g.cols_per_image();
    for (i, img) in images.chunks_exact_mut(g.h * g.w * g.c).enumerate() {
        col2im(&cols[i * cpi..][..cpi], g, img);
        then(img);
    }
}

#[inline(always)]
fn col2im_body(cols: &[f32], g: &ConvGeom, img: &mut [f32]) {
    let (c, rl, run) = (g.c, g.row_len(), g.kw * g.c);
    for oy in 0..g.oh {
        for ox in 0..g.ow {
            let row = &cols[(oy * g.ow + ox) * rl..][..rl];
            let ix0 = (ox * g.stride) as isize - g.pad as isize;
            let inside = ix0 >= 0 && ix0 as usize + g.kw <= g.w;
            for ky in 0..g.kh {
                let iy = (oy * g.stride + ky) as isize - g.pad as isize;
                if iy < 0 || iy >= g.h as isize {
                    continue;
                }
                if inside {
                    // The whole kernel row lands on one contiguous run of the image.
                    let dst = &mut img[(iy as usize * g.w + ix0 as usize) * c..][..run];
                    for (d, s) in dst.iter_mut().zip(&row[ky * run..][..run]) {
                        *d += s;
                    }
                    continue;
                }
                for kx in 0..g.kw {
                    let ix = ix0 + kx as isize;
                    if ix < 0 || ix >= g.w as isize {
                        continue;
                    }
                    let dst = &mut img[(iy as usize * g.w + ix as usize) * c..][..c];
                    let src = &row[(ky * g.kw + kx) * c..][..c];
                    for (d, s) in dst.iter_mut().zip(src) {
                        *d += s;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // col2im is the adjoint of im2col: <im2col(x), y> = <x, col2im(y)>.
    #[test]
    fn col2im_is_adjoint_of_im2col() {
        for (h, w, c, k, s, p) in [(5, 7, 2, 3, 2, 1), (6, 6, 3, 4, 2, 0), (4, 3, 1, 2, 1, 1)] {
            let g = ConvGeom::new(h, w, c, k, s, p);
            let x: Vec<f32> = (0..h * w * c).map(|i| (i as f32 * 0.7).sin()).collect();
            let y: Vec<f32> = (0..g.cols_per_image())
                .map(|i| (i as f32 * 0.3).cos())
                .collect();
            let mut cols = vec![0.0; g.cols_per_image()];
            im2col(&x, &g, &mut cols);
            let mut back = vec![0.0; h * w * c];
            col2im(&y, &g, &mut back);
            let lhs: f64 = cols.iter().zip(&y).map(|(a, b)| (a * b) as f64).sum();
            let rhs: f64 = x.iter().zip(&back).map(|(a, b)| (a * b) as f64).sum();
            assert!((lhs - rhs).abs() < 1e-4, "{lhs} vs {rhs}");
        }
    }

    // Generated rows are im2col piece by piece, across image boundaries: the same numbers.
    #[test]
    fn generated_rows_match_whole_im2col() {
        let g = ConvGeom::new(6, 5, 3, 3, 2, 1);
        let (hwc, cpi, rl) = (6 * 5 * 3, g.cols_per_image(), g.row_len());
        let x: Vec<f32> = (0..2 * hwc).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut cols = vec![0.0; 2 * cpi];
        for i in 0..2 {
            im2col(&x[i * hwc..][..hwc], &g, &mut cols[i * cpi..][..cpi]);
        }
        let rows = 2 * g.oh * g.ow;
        let mut gen = vec![0.0; rows * rl];
        for first in (0..rows).step_by(5) {
            let n = 5.min(rows - first);
            im2col_rows(&x, &g, first, &mut gen[first * rl..][..n * rl]);
        }
        assert_eq!(gen, cols);
    }
}
