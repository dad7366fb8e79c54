//! Row-major GEMM: `C = beta·C + A·B` with optional transposes, on faer's f32 kernels or, in
//! [`crate::Compute::Bf16`] mode, on AMX tiles ([`super::gemm_bf16`]).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::compute;

/// Whether an operand is used as stored or transposed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trans {
    /// Use the matrix as stored.
    No,
    /// Use its transpose.
    Yes,
}

/// Computes `C (m×n) = [C +] op(A) · op(B)` for row-major slices, where `op(A)` is `m×k` and
/// `op(B)` is `k×n`; `A` is stored `m×k` (or `k×m` when transposed), `B` is stored `k×n` (or `n×k`).
/// With `accumulate` the product is added to `C`, otherwise `C` is overwritten.
///
/// In bf16 mode, products at least [`compute::amx_min`] in every dimension
/// ([`compute::uses_tiles`]) run on AMX tiles with bf16 operands; smaller ones, where packing the operands costs more than
/// the tiles save, stay f32.
///
/// # Panics
/// If a slice length does not match its dimensions.
#[allow(clippy::too_many_arguments)]
#[track_caller]
pub fn gemm(
    c: &mut [f32],
    a: &[f32],
    ta: Trans,
    b: &[f32],
    tb: Trans,
    m: usize,
    k: usize,
    n: usize,
    accumulate: bool,
    par: Par,
) {
    assert_eq!(c.len(), m * n, "gemm: C has {} values for {m}x{n}", c.len());
    assert_eq!(a.len(), m * k, "gemm: A has {} values for {m}x{k}", a.len());
    assert_eq!(b.len(), k * n, "gemm: B has {} values for {k}x{n}", b.len());
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c.fill(0.0);
        }
        return;
    }
    if compute::uses_tiles(m, k, n) {
        // SAFETY: `active` is bf16 only where AMX is available; lengths are checked above.
        unsafe {
            super::gemm_bf16::gemm_bf16(c, a, ta, b, tb, m, k, n, accumulate, par.degree());
        }
        return;
    }
    if m == 1 && ta == Trans::No && tb == Trans::Yes {
        // One row times a row-major `[n, k]` matrix, transposed: `n` dot products. This is a
        // layer's forward pass at batch 1 (acting), where faer's general path is slower.
        if row_times_transposed(c, a, b, k, accumulate) {
            return;
        }
    }
    let am = match ta {
        Trans::No => MatRef::from_row_major_slice(a, m, k),
        Trans::Yes => MatRef::from_row_major_slice(a, k, m).transpose(),
    };
    let bm = match tb {
        Trans::No => MatRef::from_row_major_slice(b, k, n),
        Trans::Yes => MatRef::from_row_major_slice(b, n, k).transpose(),
    };
    let cm = MatMut::from_row_major_slice_mut(c, m, n);
    let beta = if accumulate {
        Accum::Add
    } else {
        Accum::Replace
    };
    split_product(cm, beta, am, bm, par.degree());
    super::vzeroupper::clear_upper_state();
}

/// Rows (or columns) of `C` per part are a multiple of this: whole register blocks of faer's
/// micro-kernels.
const SPLIT_ALIGN: usize = 16;

/// `C = [C +] A·B` with `C` split into `parts` blocks of rows (or of columns, when it is wider
/// than tall), each a sequential faer product on [`crate::threads::run_parts`]'s helpers. The
/// blocks depend only on the shape and `parts`, so the result does too.
fn split_product(
    c: MatMut<'_, f32>,
    beta: Accum,
    a: MatRef<'_, f32>,
    b: MatRef<'_, f32>,
    parts: usize,
) {
    let (m, n) = (c.nrows(), c.ncols());
    let by_rows = m >= n;
    let len = if by_rows { m } else { n };
    let per = len.div_ceil(parts.max(1)).next_multiple_of(SPLIT_ALIGN);
    if parts <= 1 || per >= len {
        matmul(c, beta, a, b, 1.0f32, Par::Seq);
        return;
    }
    let mut blocks = Vec::with_capacity(len.div_ceil(per));
    let mut rest = c;
    let mut start = 0;
    while start < len {
        let size = per.min(len - start);
        let (head, tail) = if by_rows {
            rest.split_at_row_mut(size)
        } else {
            rest.split_at_col_mut(size)
        };
        let (a, b) = if by_rows {
            (a.subrows(start, size), b)
        } else {
            (a, b.subcols(start, size))
        };
        blocks.push((head, a, b));
        rest = tail;
        start += size;
    }
    crate::threads::map_parts(blocks, |_, (c, a, b)| {
        matmul(c, beta, a, b, 1.0f32, Par::Seq)
    });
}

/// `c[j] (+)= Σ_p a[p]·b[j·k + p]` for `j < c.len()`: `n` dot products. Returns false (and
/// does nothing) where no specialised kernel exists for this CPU.
#[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
fn row_times_transposed(c: &mut [f32], a: &[f32], b: &[f32], k: usize, accumulate: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    if super::simd::has_avx512() {
        // SAFETY: the CPU has AVX-512F and FMA; the slices have the lengths the kernel reads
        // (asserted by the caller: a has k values, b has c.len()·k).
        unsafe { dots_avx512(c, a, b, k, accumulate) };
        return true;
    }
    false
}

/// Four rows of `b` at a time, sixteen lanes each, the tail of `k` under a mask.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
unsafe fn dots_avx512(c: &mut [f32], a: &[f32], b: &[f32], k: usize, accumulate: bool) {
    use std::arch::x86_64::*;
    let n = c.len();
    let body = k / 16 * 16;
    let tail_mask: __mmask16 = ((1u32 << (k - body)) - 1) as __mmask16;
    let (ap, bp) = (a.as_ptr(), b.as_ptr());
    let load_x = |p: usize| _mm512_loadu_ps(ap.add(p));
    let mut j = 0;
    while j + 4 <= n {
        let rows = [
            bp.add(j * k),
            bp.add((j + 1) * k),
            bp.add((j + 2) * k),
            bp.add((j + 3) * k),
        ];
        let mut acc = [_mm512_setzero_ps(); 4];
        let mut p = 0;
        while p < body {
            let x = load_x(p);
            for r in 0..4 {
                acc[r] = _mm512_fmadd_ps(x, _mm512_loadu_ps(rows[r].add(p)), acc[r]);
            }
            p += 16;
        }
        if body < k {
            let x = _mm512_maskz_loadu_ps(tail_mask, ap.add(body));
            for r in 0..4 {
                let w = _mm512_maskz_loadu_ps(tail_mask, rows[r].add(body));
                acc[r] = _mm512_fmadd_ps(x, w, acc[r]);
            }
        }
        for r in 0..4 {
            let v = _mm512_reduce_add_ps(acc[r]);
            c[j + r] = if accumulate { c[j + r] + v } else { v };
        }
        j += 4;
    }
    while j < n {
        let row = bp.add(j * k);
        let mut acc = _mm512_setzero_ps();
        let mut p = 0;
        while p < body {
            acc = _mm512_fmadd_ps(load_x(p), _mm512_loadu_ps(row.add(p)), acc);
            p += 16;
        }
        if body < k {
            let x = _mm512_maskz_loadu_ps(tail_mask, ap.add(body));
            let w = _mm512_maskz_loadu_ps(tail_mask, row.add(body));
            acc = _mm512_fmadd_ps(x, w, acc);
        }
        let v = _mm512_reduce_add_ps(acc);
        c[j] = if accumulate { c[j] + v } else { v };
        j += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    fn transpose(x: &[f32], r: usize, c: usize) -> Vec<f32> {
        let mut t = vec![0.0; r * c];
        for i in 0..r {
            for j in 0..c {
                t[j * r + i] = x[i * c + j];
            }
        }
        t
    }

    // These test the f32 kernels; the bf16 path has its own tests against an f64 product.
    #[test]
    fn all_transpose_combinations_match_naive() {
        crate::compute::with_compute(crate::Compute::F32, all_transpose_combinations_f32);
    }

    fn all_transpose_combinations_f32() {
        let (m, k, n) = (7, 5, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let want = naive(&a, &b, m, k, n);
        let at = transpose(&a, m, k);
        let bt = transpose(&b, k, n);
        for (aa, ta) in [(&a, Trans::No), (&at, Trans::Yes)] {
            for (bb, tb) in [(&b, Trans::No), (&bt, Trans::Yes)] {
                let mut c = vec![1.0; m * n];
                gemm(&mut c, aa, ta, bb, tb, m, k, n, true, Par::Seq);
                for (x, w) in c.iter().zip(&want) {
                    assert!((x - 1.0 - w).abs() < 1e-5, "{ta:?} {tb:?}");
                }
            }
        }
    }

    // Batch-1 products take the dot-product kernel: every remainder of 4 rows and 16 lanes.
    #[test]
    fn single_row_products_match_naive() {
        crate::compute::with_compute(crate::Compute::F32, single_row_products_f32);
    }

    fn single_row_products_f32() {
        for (k, n) in [(1, 1), (15, 3), (16, 4), (17, 5), (230, 7), (400, 9)] {
            let a: Vec<f32> = (0..k).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
            let want = naive(&a, &transpose(&b, n, k), 1, k, n);
            for accumulate in [false, true] {
                let mut c = vec![0.5; n];
                gemm(
                    &mut c,
                    &a,
                    Trans::No,
                    &b,
                    Trans::Yes,
                    1,
                    k,
                    n,
                    accumulate,
                    Par::Seq,
                );
                let base = if accumulate { 0.5 } else { 0.0 };
                for (x, w) in c.iter().zip(&want) {
                    assert!(
                        (x - base - w).abs() < 1e-4 * w.abs().max(1.0),
                        "k {k} n {n}"
                    );
                }
            }
        }
    }

    // Products split over the helpers: tall ones by rows, wide ones by columns, with parts that
    // do not divide the size (and more parts than blocks), every transpose, both accumulations.
    #[test]
    fn split_products_match_naive() {
        crate::compute::with_compute(crate::Compute::F32, split_products_f32);
    }

    fn split_products_f32() {
        for (m, k, n) in [(70, 9, 5), (5, 9, 70), (33, 17, 33), (17, 3, 16)] {
            let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
            let want = naive(&a, &b, m, k, n);
            let (at, bt) = (transpose(&a, m, k), transpose(&b, k, n));
            for parts in [2, 3, 8] {
                for (aa, ta) in [(&a, Trans::No), (&at, Trans::Yes)] {
                    for (bb, tb) in [(&b, Trans::No), (&bt, Trans::Yes)] {
                        for accumulate in [false, true] {
                            let mut c = vec![1.0; m * n];
                            let par = Par::rayon(parts);
                            gemm(&mut c, aa, ta, bb, tb, m, k, n, accumulate, par);
                            let base = if accumulate { 1.0 } else { 0.0 };
                            for (x, w) in c.iter().zip(&want) {
                                assert!(
                                    (x - base - w).abs() < 1e-5,
                                    "{m}x{k}x{n} in {parts} parts, {ta:?} {tb:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
