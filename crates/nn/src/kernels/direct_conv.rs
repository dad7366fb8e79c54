//! Direct convolution for few channels: the three products of a convolution computed from the
//! images themselves, with the accumulators in vector registers, instead of im2col + GEMM.
//!
//! With 8 to 64 channels on the vector side a convolution's GEMM has an inner or outer dimension
//! of 8–64 and an operand of `oh·ow·k²·c` unfolded values that is written once and read once
//! (the `cpu` preset's decoder writes 25 M values of columns per batch for its third layer). Here
//! every product reads the images in place, one block of outputs at a time:
//!
//! - [`gather`], `y[o, :] += Σ_t x[in(o, t)] · Wᵀ[t, :]`: the forward pass of a convolution (and
//!   the input gradient of a transposed one), vectorised over the `c_o` output channels, for a
//!   block of `64 / c_o` output pixels at once;
//! - [`Scatter`], `x[in(o, ky), run] += Σ_co g[o, co] · W[co, ky, run]`: the input gradient of a
//!   convolution (the forward pass of a transposed one), vectorised along a kernel row's
//!   contiguous run of `kw·c` values, four vectors of two neighbouring pixels at once;
//! - [`correlate`], `∂Wᵀ[t, :] += Σ_o x[in(o, t)] · g[o, :]`: the weight gradient of both,
//!   vectorised over `c_o`, for a block of `64 / c_o` taps at once.
//!
//! `t = (ky, kx, c)` runs over the `K = kh·kw·c` taps in weight order, and `in(o, t)` is the input
//! value that tap `t` of output pixel `o` reads. Only unpadded convolutions (`pad = 0`, as in
//! every layer of the DreamerV1 encoder and decoder) with `c_o ∈ {8, 16, 32}` take this path
//! ([`applies`]); it needs FMA. Every output is summed in one fixed order (taps, then pixels,
//! image by image), so results do not depend on the thread count.

use super::im2col::ConvGeom;
use super::simd::with_fma;

/// Lanes of the vectors the kernels are written for.
const LANES: usize = 8;

/// Eight f32 lanes: an AVX register on x86-64 (the kernels run inside [`with_fma`], which
/// compiles them with AVX2 and FMA or AVX-512); elsewhere an array, never used, since
/// [`with_fma`] then declines.
#[derive(Clone, Copy)]
struct V8(
    #[cfg(target_arch = "x86_64")] std::arch::x86_64::__m256,
    #[cfg(not(target_arch = "x86_64"))] [f32; LANES],
);

#[cfg(target_arch = "x86_64")]
impl V8 {
    #[inline(always)]
    fn zero() -> Self {
        // SAFETY (all methods): called only inside `with_fma`, on a CPU with AVX2 and FMA; the
        // pointers' callers guarantee eight readable or writable values.
        V8(unsafe { std::arch::x86_64::_mm256_setzero_ps() })
    }
    #[inline(always)]
    fn splat(v: f32) -> Self {
        V8(unsafe { std::arch::x86_64::_mm256_set1_ps(v) })
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        V8(unsafe { std::arch::x86_64::_mm256_loadu_ps(p) })
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        unsafe { std::arch::x86_64::_mm256_storeu_ps(p, self.0) }
    }
    /// `self + a·b`, rounded once.
    #[inline(always)]
    fn mul_add(self, a: V8, b: V8) -> Self {
        V8(unsafe { std::arch::x86_64::_mm256_fmadd_ps(a.0, b.0, self.0) })
    }
    #[inline(always)]
    fn add(self, o: V8) -> Self {
        V8(unsafe { std::arch::x86_64::_mm256_add_ps(self.0, o.0) })
    }
    #[inline(always)]
    fn to_array(self) -> [f32; LANES] {
        let mut a = [0.0; LANES];
        unsafe { self.store(a.as_mut_ptr()) };
        a
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl V8 {
    fn zero() -> Self {
        V8([0.0; LANES])
    }
    fn splat(v: f32) -> Self {
        V8([v; LANES])
    }
    unsafe fn load(p: *const f32) -> Self {
        V8(unsafe { std::ptr::read_unaligned(p as *const [f32; LANES]) })
    }
    unsafe fn store(self, p: *mut f32) {
        unsafe { std::ptr::write_unaligned(p as *mut [f32; LANES], self.0) }
    }
    fn mul_add(self, a: V8, b: V8) -> Self {
        V8(std::array::from_fn(|j| a.0[j].mul_add(b.0[j], self.0[j])))
    }
    fn add(self, o: V8) -> Self {
        V8(std::array::from_fn(|j| self.0[j] + o.0[j]))
    }
    fn to_array(self) -> [f32; LANES] {
        self.0
    }
}

/// Whether a convolution of geometry `g` with `c_o` channels on the vector side (a convolution's
/// outputs; a transposed convolution's inputs) runs here: no padding, `c_o ∈ {8, 16, 32}`, a CPU
/// with FMA, and [`path`] choosing it. (The kernels take `c_o = 64` as well, but the `cpu`
/// preset's last encoder layer, 32 → 64 channels on 6×6 images, measured 1.7× faster as
/// im2col + GEMM.)
pub fn applies(g: &ConvGeom, c_o: usize) -> bool {
    g.pad == 0
        && matches!(c_o, 8 | 16 | 32)
        && match path() {
            Path::Direct => true,
            Path::Gemm => false,
            Path::Auto => crate::compute::active() == crate::Compute::F32,
        }
}

/// Which path the few-channel convolutions take, from `NN_CONV` (read once).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// `NN_CONV` unset or `auto`: the direct kernels in f32 compute mode; in bf16 mode the
    /// im2col + GEMM path that every committed bf16 record was made with, so that evaluating
    /// those records reproduces them bit for bit (the direct kernels sum in another order).
    Auto,
    /// `NN_CONV=direct`: the direct kernels in either mode.
    Direct,
    /// `NN_CONV=gemm`: im2col + GEMM, as before the direct kernels existed.
    Gemm,
}

/// The path [`applies`] follows: [`Path::Gemm`] on a CPU without FMA; otherwise as `NN_CONV`
/// says, and [`Path::Auto`] for a value it does not know (with a notice on stderr).
pub fn path() -> Path {
    use std::sync::OnceLock;
    static PATH: OnceLock<Path> = OnceLock::new();
    *PATH.get_or_init(|| {
        if with_fma(|| ()).is_none() {
            return Path::Gemm;
        }
        match std::env::var("NN_CONV").as_deref() {
            Err(_) | Ok("auto") => Path::Auto,
            Ok("direct") => Path::Direct,
            Ok("gemm") => Path::Gemm,
            Ok(other) => {
                eprintln!("NOTICE: nn: NN_CONV={other:?} is not auto, direct or gemm; using auto");
                Path::Auto
            }
        }
    })
}

/// The offset of each tap `(ky, kx, c)` from its pixel's first input value, in weight order.
pub fn tap_offsets(g: &ConvGeom) -> Vec<usize> {
    let mut offs = Vec::with_capacity(g.row_len());
    for ky in 0..g.kh {
        for kx in 0..g.kw {
            for c in 0..g.c {
                offs.push((ky * g.w + kx) * g.c + c);
            }
        }
    }
    offs
}

/// `w [c_o, K]` as `[K, c_o]`.
pub fn transpose_weight(w: &[f32], c_o: usize) -> Vec<f32> {
    let k = w.len() / c_o;
    let mut t = vec![0.0; w.len()];
    for (o, row) in w.chunks_exact(k).enumerate() {
        for (i, &v) in row.iter().enumerate() {
            t[i * c_o + o] = v;
        }
    }
    t
}

/// The offset of output pixel `o`'s first input value.
#[inline(always)]
fn pixel_base(g: &ConvGeom, o: usize) -> usize {
    ((o / g.ow) * g.stride * g.w + (o % g.ow) * g.stride) * g.c
}

/// `y [oh·ow, c_o] += conv(x)` for one image `x [h, w, c]`, with the weight transposed
/// (`wt [K, c_o]`, [`transpose_weight`]) and `offs` from [`tap_offsets`].
///
/// # Panics
/// If the slices do not fit the geometry, or without FMA ([`applies`] checks both).
pub fn gather(x: &[f32], g: &ConvGeom, wt: &[f32], c_o: usize, offs: &[usize], y: &mut [f32]) {
    check(x, g, c_o, offs);
    assert!(wt.len() == offs.len() * c_o && y.len() == g.oh * g.ow * c_o);
    with_fma(
        #[inline(always)]
        || match c_o {
            8 => gather_co::<1, 8>(x, g, wt, offs, y),
            16 => gather_co::<2, 4>(x, g, wt, offs, y),
            32 => gather_co::<4, 2>(x, g, wt, offs, y),
            64 => gather_co::<8, 1>(x, g, wt, offs, y),
            _ => unreachable!("direct_conv::gather with {c_o} channels"),
        },
    )
    .expect("direct convolution without FMA");
}

fn check(x: &[f32], g: &ConvGeom, c_o: usize, offs: &[usize]) {
    check_geometry(g, c_o);
    assert_eq!(offs.len(), g.row_len(), "direct_conv: tap offsets");
    assert_eq!(x.len(), g.h * g.w * g.c, "direct_conv: image size");
}

fn check_geometry(g: &ConvGeom, c_o: usize) {
    assert!(
        g.pad == 0 && matches!(c_o, 8 | 16 | 32 | 64),
        "direct_conv: {g:?} with {c_o} vector channels"
    );
}

/// Blocks of `P` output pixels of `NV` vectors of channels each; the last block is moved back to
/// end at the last pixel and stores only the pixels the previous blocks did not.
#[inline(always)]
fn gather_co<const NV: usize, const P: usize>(
    x: &[f32],
    g: &ConvGeom,
    wt: &[f32],
    offs: &[usize],
    y: &mut [f32],
) {
    let co = NV * LANES;
    let pixels = g.oh * g.ow;
    let mut done = 0;
    while done < pixels {
        let first = if pixels >= P { done.min(pixels - P) } else { 0 };
        let mut base = [0usize; P];
        for (p, b) in base.iter_mut().enumerate() {
            // Pixels past the end (an image of fewer than P) read pixel 0 and are not stored.
            let o = first + p;
            *b = if o < pixels { pixel_base(g, o) } else { 0 };
        }
        let mut acc = [[V8::zero(); NV]; P];
        let (xp, mut wp) = (x.as_ptr(), wt.as_ptr());
        for &off in offs {
            // SAFETY: `wt` holds `offs.len()` rows of `co` (asserted in `gather`); `base + off`
            // is the value tap `off` of a pixel reads, inside the unpadded image (`check`).
            let w: [V8; NV] = std::array::from_fn(|v| unsafe { V8::load(wp.add(v * LANES)) });
            for p in 0..P {
                let xv = V8::splat(unsafe { *xp.add(base[p] + off) });
                for v in 0..NV {
                    acc[p][v] = acc[p][v].mul_add(xv, w[v]);
                }
            }
            wp = unsafe { wp.add(co) };
        }
        for (p, a) in acc.iter().enumerate() {
            let o = first + p;
            if o >= done && o < pixels {
                add_vectors(&mut y[o * co..][..co], a);
            }
        }
        done = (first + P).min(pixels);
    }
}

/// `dst += acc`, `dst` holding the `NV` vectors' `NV·8` values.
#[inline(always)]
fn add_vectors<const NV: usize>(dst: &mut [f32], acc: &[V8; NV]) {
    assert_eq!(dst.len(), NV * LANES);
    let dst = dst.as_mut_ptr();
    for (v, a) in acc.iter().enumerate() {
        // SAFETY: `dst` holds `NV` vectors (asserted above).
        unsafe {
            let d = dst.add(v * LANES);
            V8::load(d).add(*a).store(d);
        }
    }
}

/// Kernel-row vectors are padded to a multiple of this many.
const GROUP: usize = 8;

/// The vectors of a kernel's rows: `kh` rows of `⌈kw·c / 8⌉` each, in groups of [`GROUP`].
fn run_vectors(g: &ConvGeom) -> (usize, usize) {
    let per_row = (g.kw * g.c).div_ceil(LANES);
    (per_row, (g.kh * per_row).next_multiple_of(GROUP))
}

/// The weight of [`Scatter`]: `w [c_o, kh, kw·c]` with each kernel row's run of `kw·c` values
/// zero-padded to whole vectors and each `c_o` row to whole groups of them.
fn pad_runs(w: &[f32], g: &ConvGeom, c_o: usize) -> Vec<f32> {
    let run = g.kw * g.c;
    let (per_row, vectors) = run_vectors(g);
    let mut out = vec![0.0; c_o * vectors * LANES];
    for (src, dst) in w
        .chunks_exact(g.kh * run)
        .zip(out.chunks_exact_mut(vectors * LANES))
    {
        for (s, d) in src
            .chunks_exact(run)
            .zip(dst.chunks_exact_mut(per_row * LANES))
        {
            d[..run].copy_from_slice(s);
        }
    }
    out
}

/// The input-gradient product `x [h, w, c] += convᵀ(gy)` of one weight `[c_o, kh, kw, c]`,
/// prepared for [`Scatter::add`], image after image: every output pixel adds
/// `Σ_co gy[o, co] · W[co, ky, ·]` into the runs of `kw·c` values its kernel rows cover, two
/// neighbouring pixels sharing each weight vector they load.
///
/// (Computing each phase `(iy mod s, ix mod s)` of the image as a stride-1 [`gather`] of the
/// zero-bordered `gy`, which writes each image value once, was measured slower: the border
/// and, for k = 5, the zero taps cost 33–44 % more multiply-adds.)
pub struct Scatter {
    g: ConvGeom,
    c_o: usize,
    /// The weight from [`pad_runs`].
    wp: Vec<f32>,
    /// Where each kernel-row vector lands relative to its pixel's first input value, and how
    /// many of its lanes are real (the padding vectors of the last group have none).
    x_off: Vec<usize>,
    lanes: Vec<usize>,
}

impl Scatter {
    /// Prepares `w [c_o, kh, kw, c]` for images of geometry `g`.
    ///
    /// # Panics
    /// If `w` does not fit, or the geometry is not one [`applies`] accepts.
    pub fn new(w: &[f32], g: &ConvGeom, c_o: usize) -> Self {
        check_geometry(g, c_o);
        assert_eq!(w.len(), c_o * g.row_len(), "direct_conv: weight size");
        let run = g.kw * g.c;
        let (per_row, vectors) = run_vectors(g);
        let (mut x_off, mut lanes) = (vec![0; vectors], vec![0; vectors]);
        for ky in 0..g.kh {
            for v in 0..per_row {
                x_off[ky * per_row + v] = ky * g.w * g.c + v * LANES;
                lanes[ky * per_row + v] = LANES.min(run - v * LANES);
            }
        }
        Scatter {
            g: *g,
            c_o,
            wp: pad_runs(w, g, c_o),
            x_off,
            lanes,
        }
    }

    /// `x [h, w, c] += convᵀ(gy)` for one image's output gradient `gy [oh·ow, c_o]`, group by
    /// group of [`PAIR_GROUP`] vectors of the kernel rows.
    ///
    /// # Panics
    /// If the slices do not fit the geometry.
    pub fn add(&self, gy: &[f32], x: &mut [f32]) {
        let (g, c_o, wp) = (&self.g, self.c_o, &self.wp);
        assert_eq!(x.len(), g.h * g.w * g.c, "direct_conv: image size");
        assert_eq!(
            gy.len(),
            g.oh * g.ow * c_o,
            "direct_conv: output gradient size"
        );
        let vectors = self.x_off.len();
        let w_row = vectors * LANES;
        with_fma(
            #[inline(always)]
            || {
                let row_step = g.stride * g.w * g.c;
                let col_step = g.stride * g.c;
                for group in 0..vectors / PAIR_GROUP {
                    let units = group * PAIR_GROUP..(group + 1) * PAIR_GROUP;
                    let x_off: &[usize; PAIR_GROUP] = self.x_off[units.clone()].try_into().unwrap();
                    let lanes: &[usize; PAIR_GROUP] = self.lanes[units].try_into().unwrap();
                    let w = wp[group * PAIR_GROUP * LANES..].as_ptr();
                    for oy in 0..g.oh {
                        let mut ox = 0;
                        // Two neighbouring pixels share each weight vector they load.
                        while ox < g.ow {
                            let o = oy * g.ow + ox;
                            let base = oy * row_step + ox * col_step;
                            let pixels = if ox + 1 < g.ow { 2 } else { 1 };
                            let go = &gy[o * c_o..][..pixels * c_o];
                            let xs = &mut x[base..];
                            if pixels == 2 {
                                scatter_group::<2>(go, c_o, w, w_row, x_off, lanes, col_step, xs);
                            } else {
                                scatter_group::<1>(go, c_o, w, w_row, x_off, lanes, col_step, xs);
                            }
                            ox += pixels;
                        }
                    }
                }
            },
        )
        .expect("direct convolution without FMA");
    }
}

/// Vectors of kernel rows one [`scatter_group`] accumulates for each of its pixels.
const PAIR_GROUP: usize = 4;

/// `P` neighbouring pixels (`col_step` apart in `x`), output gradients `go [P, c_o]`: each adds
/// its `Σ_co go[p, co] · W[co, units]` into `x`, pixel after pixel.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scatter_group<const P: usize>(
    go: &[f32],
    c_o: usize,
    w: *const f32,
    w_row: usize,
    x_off: &[usize; PAIR_GROUP],
    lanes: &[usize; PAIR_GROUP],
    col_step: usize,
    x: &mut [f32],
) {
    let mut acc = [[V8::zero(); PAIR_GROUP]; P];
    let mut wr = w;
    for co in 0..c_o {
        let b: [V8; P] = std::array::from_fn(|p| V8::splat(go[p * c_o + co]));
        #[allow(clippy::needless_range_loop)] // `u` indexes the accumulators of every pixel
        for u in 0..PAIR_GROUP {
            // SAFETY: `w` points at the group's vectors in the first of `c_o` rows of `w_row`
            // values (`Scatter::new` builds the weight in that size).
            let wv = unsafe { V8::load(wr.add(u * LANES)) };
            for p in 0..P {
                acc[p][u] = acc[p][u].mul_add(b[p], wv);
            }
        }
        wr = wr.wrapping_add(w_row);
    }
    for (p, acc) in acc.iter().enumerate() {
        let x = &mut x[p * col_step..];
        #[allow(clippy::needless_range_loop)] // `u` indexes three arrays
        for u in 0..PAIR_GROUP {
            // A vector with fewer real lanes adds its zero lanes to the values after the run
            // when they are inside the image (`v + 0 = v`), which saves the scalar loop.
            if lanes[u] == LANES || (lanes[u] > 0 && x_off[u] + LANES <= x.len()) {
                let dst = x[x_off[u]..][..LANES].as_mut_ptr();
                // SAFETY: `dst` holds eight values (the slice above).
                unsafe { V8::load(dst).add(acc[u]).store(dst) };
            } else if lanes[u] > 0 {
                for (d, s) in x[x_off[u]..][..lanes[u]].iter_mut().zip(acc[u].to_array()) {
                    *d += s;
                }
            }
        }
    }
}

/// `gwt [K, c_o] += Σ_o x[in(o, t)] · gy[o, :]` for one image `x [h, w, c]` and its output
/// gradient `gy [oh·ow, c_o]`: the weight gradient, transposed ([`transpose_weight`] of
/// `[K, c_o]` with `c_o = K`'s partner gives it back as `[c_o, K]`).
///
/// # Panics
/// As [`gather`].
pub fn correlate(x: &[f32], g: &ConvGeom, gy: &[f32], c_o: usize, offs: &[usize], gwt: &mut [f32]) {
    check(x, g, c_o, offs);
    assert!(gy.len() == g.oh * g.ow * c_o && gwt.len() == offs.len() * c_o);
    with_fma(
        #[inline(always)]
        || match c_o {
            8 => correlate_co::<1, 8>(x, g, gy, offs, gwt),
            16 => correlate_co::<2, 4>(x, g, gy, offs, gwt),
            32 => correlate_co::<4, 2>(x, g, gy, offs, gwt),
            64 => correlate_co::<8, 1>(x, g, gy, offs, gwt),
            _ => unreachable!("direct_conv::correlate with {c_o} channels"),
        },
    )
    .expect("direct convolution without FMA");
}

/// Blocks of `Q` taps of `NV` vectors of channels each; the last block is moved back like
/// [`gather_co`]'s pixels.
#[inline(always)]
fn correlate_co<const NV: usize, const Q: usize>(
    x: &[f32],
    g: &ConvGeom,
    gy: &[f32],
    offs: &[usize],
    gwt: &mut [f32],
) {
    let co = NV * LANES;
    let taps = offs.len();
    let row_step = g.stride * g.w * g.c;
    let col_step = g.stride * g.c;
    let mut done = 0;
    while done < taps {
        let first = if taps >= Q { done.min(taps - Q) } else { 0 };
        let mut off = [0usize; Q];
        for (q, o) in off.iter_mut().enumerate() {
            *o = offs[(first + q).min(taps - 1)];
        }
        let mut acc = [[V8::zero(); NV]; Q];
        let (xp, mut gp) = (x.as_ptr(), gy.as_ptr());
        for oy in 0..g.oh {
            let mut base = oy * row_step;
            for _ in 0..g.ow {
                // SAFETY: `gy` holds `oh·ow` rows of `co` (asserted in `correlate`); reads of
                // `x` as in `gather_co`.
                let gv: [V8; NV] = std::array::from_fn(|v| unsafe { V8::load(gp.add(v * LANES)) });
                for q in 0..Q {
                    let xv = V8::splat(unsafe { *xp.add(base + off[q]) });
                    for v in 0..NV {
                        acc[q][v] = acc[q][v].mul_add(xv, gv[v]);
                    }
                }
                base += col_step;
                gp = unsafe { gp.add(co) };
            }
        }
        for (q, a) in acc.iter().enumerate() {
            let t = first + q;
            if t >= done && t < taps {
                add_vectors(&mut gwt[t * co..][..co], a);
            }
        }
        done = (first + Q).min(taps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                (((i as u32).wrapping_mul(2654435761) ^ seed.wrapping_mul(40503)) % 1000) as f32
                    / 500.0
                    - 1.0
            })
            .collect()
    }

    /// `y[o, co] = Σ_{ky, kx, c} x[oy·s + ky, ox·s + kx, c] · w[co, ky, kx, c]` in f64.
    fn reference(x: &[f32], g: &ConvGeom, w: &[f32], c_o: usize) -> Vec<f64> {
        let mut y = vec![0.0; g.oh * g.ow * c_o];
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                for co in 0..c_o {
                    let mut s = 0.0f64;
                    for ky in 0..g.kh {
                        for kx in 0..g.kw {
                            for c in 0..g.c {
                                let xi =
                                    ((oy * g.stride + ky) * g.w + ox * g.stride + kx) * g.c + c;
                                let wi = ((co * g.kh + ky) * g.kw + kx) * g.c + c;
                                s += x[xi] as f64 * w[wi] as f64;
                            }
                        }
                    }
                    y[(oy * g.ow + ox) * c_o + co] = s;
                }
            }
        }
        y
    }

    // Geometries of the DreamerV1 encoder and decoder at depth 8 (`cpu`), and odd ones: images
    // with fewer pixels than a block, kernel rows shorter than a vector, stride 1.
    fn cases() -> Vec<(ConvGeom, usize)> {
        if with_fma(|| ()).is_none() {
            eprintln!(
                "direct_conv: NOTICE: this CPU has no FMA, the direct kernels are not tested"
            );
            return vec![];
        }
        vec![
            (ConvGeom::new(64, 64, 1, 4, 2, 0), 8),
            (ConvGeom::new(31, 31, 8, 4, 2, 0), 16),
            (ConvGeom::new(14, 14, 16, 4, 2, 0), 32),
            (ConvGeom::new(6, 6, 32, 4, 2, 0), 64),
            (ConvGeom::new(64, 64, 1, 6, 2, 0), 8),
            (ConvGeom::new(30, 30, 8, 6, 2, 0), 16),
            (ConvGeom::new(13, 13, 16, 5, 2, 0), 32),
            (ConvGeom::new(3, 2, 3, 2, 1, 0), 8),
            (ConvGeom::new(7, 5, 2, 3, 1, 0), 16),
            (ConvGeom::new(5, 6, 5, 3, 2, 0), 64),
        ]
    }

    #[test]
    fn gather_matches_the_definition() {
        for (g, c_o) in cases() {
            let x = values(g.h * g.w * g.c, 1);
            let w = values(c_o * g.row_len(), 2);
            let mut y = values(g.oh * g.ow * c_o, 3);
            let before = y.clone();
            gather(
                &x,
                &g,
                &transpose_weight(&w, c_o),
                c_o,
                &tap_offsets(&g),
                &mut y,
            );
            for ((&got, &b), want) in y.iter().zip(&before).zip(reference(&x, &g, &w, c_o)) {
                let want = b as f64 + want;
                assert!(
                    (got as f64 - want).abs() < 1e-4 * (1.0 + want.abs()),
                    "{g:?} {c_o}: {got} vs {want}"
                );
            }
        }
    }

    // scatter is the adjoint of gather: <gather(x), gy> = <x, scatter(gy)>.
    #[test]
    fn scatter_is_the_adjoint_of_gather() {
        for (g, c_o) in cases() {
            let x = values(g.h * g.w * g.c, 4);
            let w = values(c_o * g.row_len(), 5);
            let gy = values(g.oh * g.ow * c_o, 6);
            let y = reference(&x, &g, &w, c_o);
            let lhs: f64 = y.iter().zip(&gy).map(|(a, &b)| a * b as f64).sum();
            let base = values(x.len(), 7);
            let mut gx = base.clone();
            Scatter::new(&w, &g, c_o).add(&gy, &mut gx);
            let rhs: f64 = x
                .iter()
                .zip(gx.iter().zip(&base))
                .map(|(&a, (&s, &b))| a as f64 * (s - b) as f64)
                .sum();
            assert!(
                (lhs - rhs).abs() < 1e-3 * (1.0 + lhs.abs()),
                "{g:?} {c_o}: {lhs} vs {rhs}"
            );
        }
    }

    // The weight gradient of <gather(x; w), gy> is Σ_o gy[o] ⊗ patch(o): checked entry by entry
    // against the definition.
    #[test]
    fn correlate_matches_the_definition() {
        for (g, c_o) in cases() {
            let x = values(g.h * g.w * g.c, 8);
            let gy = values(g.oh * g.ow * c_o, 9);
            let offs = tap_offsets(&g);
            let mut gwt = vec![0.5; offs.len() * c_o];
            correlate(&x, &g, &gy, c_o, &offs, &mut gwt);
            let gw = transpose_weight(&gwt, offs.len());
            for co in 0..c_o {
                for (t, &off) in offs.iter().enumerate() {
                    let mut want = 0.5f64;
                    for o in 0..g.oh * g.ow {
                        want += x[pixel_base(&g, o) + off] as f64 * gy[o * c_o + co] as f64;
                    }
                    let got = gw[co * offs.len() + t] as f64;
                    assert!(
                        (got - want).abs() < 1e-4 * (1.0 + want.abs()),
                        "{g:?} {c_o} ({co}, {t}): {got} vs {want}"
                    );
                }
            }
        }
    }
}
