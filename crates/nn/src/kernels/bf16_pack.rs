//! Packing f32 operands into bf16 AMX tile order.
//!
//! A block is 32 rows of `A` (or 32 columns of `B`) over all of K, in steps of 32 along K; each
//! step holds two tiles of 16 × 32 bf16 (`STEP` values), zero-padded past the matrix. `A`'s tile
//! rows are its rows; `B`'s tile row `q` holds, for 16 columns, the pairs `(B[2q][j],
//! B[2q+1][j])` (the layout `tdpbf16ps` reads). Values are rounded to the nearest bf16, ties to
//! even, by `vcvtne2ps2bf16` (which also flushes f32 subnormals to zero, as the tiles would).

#[cfg(test)]
use super::amx::{to_bf16, TILE_K};
use super::amx::{TILE_ELEMS, TILE_ROWS};
#[cfg(test)]
use super::gemm::Trans;

pub(crate) use avx512::{pack_a_block, pack_b_block, pack_b_step};

/// Rows (of `A`) or columns (of `B`) of one micro-kernel block: two tiles.
pub(crate) const BLOCK: usize = 2 * TILE_ROWS;
/// Packed elements (one block's two tiles) per step of K.
pub(crate) const STEP: usize = 2 * TILE_ELEMS;

/// Offset in a packed block of the row (of `A`) or column (of `B`) `local` (< 32) at step `s`.
#[inline(always)]
fn tile_offset(s: usize, local: usize) -> usize {
    s * STEP + (local / TILE_ROWS) * TILE_ELEMS
}

/// Packs rows `32·blk ..` of `op(A)` (m×k), one value at a time: the reference for
/// [`pack_a_block`]. Tile rows are rows of `A`, 32 values of K each.
#[cfg(test)]
fn reference_pack_a(a: &[f32], ta: Trans, m: usize, k: usize, blk: usize, out: &mut [u16]) {
    let i0 = blk * BLOCK;
    let rows = BLOCK.min(m - i0);
    out.fill(0);
    match ta {
        Trans::No => {
            for r in 0..rows {
                let src = &a[(i0 + r) * k..][..k];
                for (s, part) in src.chunks(TILE_K).enumerate() {
                    let dst =
                        &mut out[tile_offset(s, r) + (r % TILE_ROWS) * TILE_K..][..part.len()];
                    for (d, &x) in dst.iter_mut().zip(part) {
                        *d = to_bf16(x);
                    }
                }
            }
        }
        Trans::Yes => {
            // Stored k×m: row p of storage holds column p of op(A).
            for p in 0..k {
                let src = &a[p * m + i0..][..rows];
                let (s, kk) = (p / TILE_K, p % TILE_K);
                for (r, &x) in src.iter().enumerate() {
                    out[tile_offset(s, r) + (r % TILE_ROWS) * TILE_K + kk] = to_bf16(x);
                }
            }
        }
    }
}

/// Packs columns `32·blk ..` of `op(B)` (k×n), one value at a time: the reference for
/// [`pack_b_block`]. Tile row `q` holds, for 16 columns, the pairs
/// `(B[2q][j], B[2q+1][j])` of its step of K.
#[cfg(test)]
fn reference_pack_b(b: &[f32], tb: Trans, k: usize, n: usize, blk: usize, out: &mut [u16]) {
    let j0 = blk * BLOCK;
    let cols = BLOCK.min(n - j0);
    out.fill(0);
    let at = |p: usize, c: usize| {
        let (s, kk) = (p / TILE_K, p % TILE_K);
        tile_offset(s, c) + (kk / 2) * TILE_K + (c % TILE_ROWS) * 2 + kk % 2
    };
    match tb {
        Trans::No => {
            for p in 0..k {
                let src = &b[p * n + j0..][..cols];
                for (c, &x) in src.iter().enumerate() {
                    out[at(p, c)] = to_bf16(x);
                }
            }
        }
        Trans::Yes => {
            // Stored n×k: row j of storage holds column j of op(B).
            for c in 0..cols {
                let src = &b[(j0 + c) * k..][..k];
                for (p, &x) in src.iter().enumerate() {
                    out[at(p, c)] = to_bf16(x);
                }
            }
        }
    }
}

/// The packing itself, with AVX-512.
mod avx512 {
    use std::arch::x86_64::*;

    use super::super::amx::{TILE_ELEMS, TILE_K, TILE_ROWS};
    use super::super::gemm::Trans;
    use super::{tile_offset, BLOCK, STEP};

    /// Lanes `0..len` (at most 16) set.
    #[inline(always)]
    fn mask(len: usize) -> __mmask16 {
        ((1u32 << len.min(16)) - 1) as __mmask16
    }

    /// Up to 16 values from `p`, zeros past `len` (lanes past `len` are not read, so `p` may
    /// point past the end of the matrix when `len` is 0).
    #[inline(always)]
    unsafe fn load(p: *const f32, len: usize) -> __m512 {
        _mm512_maskz_loadu_ps(mask(len), p)
    }

    /// 32 bf16: `lo`'s 16 values, then `hi`'s.
    #[inline(always)]
    unsafe fn convert(lo: __m512, hi: __m512) -> __m512i {
        std::mem::transmute::<__m512bh, __m512i>(_mm512_cvtne2ps_pbh(hi, lo))
    }

    /// 16 pairs `(x0[i], x1[i])` as bf16.
    #[inline(always)]
    unsafe fn interleave(x0: __m512, x1: __m512) -> __m512i {
        const IDX: [u16; 32] = {
            let mut idx = [0u16; 32];
            let mut i = 0;
            while i < 16 {
                idx[2 * i] = i as u16;
                idx[2 * i + 1] = 16 + i as u16;
                i += 1;
            }
            idx
        };
        _mm512_permutexvar_epi16(_mm512_loadu_si512(IDX.as_ptr().cast()), convert(x0, x1))
    }

    /// Transposes 16 vectors of 16 32-bit lanes.
    #[inline(always)]
    unsafe fn transpose(r: &mut [__m512i; 16]) {
        let mut t = [_mm512_setzero_si512(); 16];
        for i in 0..8 {
            t[2 * i] = _mm512_unpacklo_epi32(r[2 * i], r[2 * i + 1]);
            t[2 * i + 1] = _mm512_unpackhi_epi32(r[2 * i], r[2 * i + 1]);
        }
        for i in 0..4 {
            r[4 * i] = _mm512_unpacklo_epi64(t[4 * i], t[4 * i + 2]);
            r[4 * i + 1] = _mm512_unpackhi_epi64(t[4 * i], t[4 * i + 2]);
            r[4 * i + 2] = _mm512_unpacklo_epi64(t[4 * i + 1], t[4 * i + 3]);
            r[4 * i + 3] = _mm512_unpackhi_epi64(t[4 * i + 1], t[4 * i + 3]);
        }
        for h in 0..2 {
            for j in 0..4 {
                t[8 * h + j] = _mm512_shuffle_i32x4::<0x88>(r[8 * h + j], r[8 * h + 4 + j]);
                t[8 * h + 4 + j] = _mm512_shuffle_i32x4::<0xdd>(r[8 * h + j], r[8 * h + 4 + j]);
            }
        }
        for j in 0..8 {
            r[j] = _mm512_shuffle_i32x4::<0x88>(t[j], t[8 + j]);
            r[8 + j] = _mm512_shuffle_i32x4::<0xdd>(t[j], t[8 + j]);
        }
    }

    #[inline(always)]
    unsafe fn store(out: &mut [u16], at: usize, v: __m512i) {
        debug_assert!(at + 32 <= out.len());
        _mm512_storeu_si512(out.as_mut_ptr().add(at).cast(), v);
    }

    /// Packs rows `32·blk ..` of `op(A)` (m×k) into `out` (one block, `steps · STEP` values):
    /// tile rows are rows of `A`, 32 values of K each.
    ///
    /// Writes every value of `out` (padding included).
    ///
    /// # Safety
    /// The CPU has AVX-512 F/BW and BF16; `out` is one packed block.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub(crate) unsafe fn pack_a_block(
        a: &[f32],
        ta: Trans,
        m: usize,
        k: usize,
        blk: usize,
        out: &mut [u16],
    ) {
        let i0 = blk * BLOCK;
        let rows = BLOCK.min(m - i0);
        let steps = k.div_ceil(TILE_K);
        match ta {
            Trans::No => {
                for r in 0..BLOCK {
                    for s in 0..steps {
                        let v = if r < rows {
                            let len = (k - s * TILE_K).min(TILE_K);
                            let p = a.as_ptr().wrapping_add((i0 + r) * k + s * TILE_K);
                            convert(
                                load(p, len),
                                load(p.wrapping_add(16), len.saturating_sub(16)),
                            )
                        } else {
                            _mm512_setzero_si512()
                        };
                        store(out, tile_offset(s, r) + (r % TILE_ROWS) * TILE_K, v);
                    }
                }
            }
            Trans::Yes => {
                // Stored k×m. Pairs of storage rows give, for 16 rows of op(A), the pair of K
                // values of one tile column; the transpose turns them into tile rows.
                for half in 0..2 {
                    let r0 = half * TILE_ROWS;
                    let len = rows.saturating_sub(r0).min(TILE_ROWS);
                    for s in 0..steps {
                        let mut v = [_mm512_setzero_si512(); 16];
                        for (q, vq) in v.iter_mut().enumerate() {
                            let p = s * TILE_K + 2 * q;
                            let row = |p: usize| {
                                if p < k {
                                    load(a.as_ptr().wrapping_add(p * m + i0 + r0), len)
                                } else {
                                    _mm512_setzero_ps()
                                }
                            };
                            *vq = interleave(row(p), row(p + 1));
                        }
                        transpose(&mut v);
                        for (r, vr) in v.iter().enumerate() {
                            store(out, tile_offset(s, r0) + r * TILE_K, *vr);
                        }
                    }
                }
            }
        }
    }

    /// Packs columns `32·blk ..` of `op(B)` (k×n) into `out` (one block): tile row `q` of a
    /// step holds, for 16 columns, the pairs `(B[2q][j], B[2q+1][j])` of that step of K.
    /// Writes every value of `out`.
    ///
    /// # Safety
    /// As [`pack_a_block`].
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub(crate) unsafe fn pack_b_block(
        b: &[f32],
        tb: Trans,
        k: usize,
        n: usize,
        blk: usize,
        out: &mut [u16],
    ) {
        let j0 = blk * BLOCK;
        let cols = BLOCK.min(n - j0);
        let steps = k.div_ceil(TILE_K);
        for half in 0..2 {
            let c0 = half * TILE_ROWS;
            let len = cols.saturating_sub(c0).min(TILE_ROWS);
            for s in 0..steps {
                let base = tile_offset(s, c0);
                match tb {
                    Trans::No => {
                        // Stored k×n: two storage rows interleave into one tile row.
                        let rows = (k - s * TILE_K).min(TILE_K);
                        let src = b.as_ptr().wrapping_add(s * TILE_K * n);
                        pack_b_half_step(
                            src,
                            rows,
                            n,
                            j0 + c0,
                            len,
                            &mut out[base..][..TILE_ELEMS],
                        );
                    }
                    Trans::Yes => {
                        // Stored n×k: 32 values of K of one column are 16 pairs in order; the
                        // transpose puts each pair in its tile row.
                        let mut v = [_mm512_setzero_si512(); 16];
                        let kl = (k - s * TILE_K).min(TILE_K);
                        for (c, vc) in v.iter_mut().enumerate().take(len) {
                            let p = b.as_ptr().wrapping_add((j0 + c0 + c) * k + s * TILE_K);
                            *vc = convert(
                                load(p, kl),
                                load(p.wrapping_add(16), kl.saturating_sub(16)),
                            );
                        }
                        transpose(&mut v);
                        for (q, vq) in v.iter().enumerate() {
                            store(out, base + q * TILE_K, *vq);
                        }
                    }
                }
            }
        }
    }

    /// One step of K of one 16-column tile of `B` from row-major rows: `src` points at the
    /// step's first row (of `rows` ≤ 32 present, each `n` long), the tile's columns start at
    /// `j0` (`len` ≤ 16 of them present); absent rows and columns are zeros.
    #[inline(always)]
    unsafe fn pack_b_half_step(
        src: *const f32,
        rows: usize,
        n: usize,
        j0: usize,
        len: usize,
        out: &mut [u16],
    ) {
        let row = |r: usize| {
            if r < rows {
                load(src.wrapping_add(r * n + j0), len)
            } else {
                _mm512_setzero_ps()
            }
        };
        for q in 0..TILE_ROWS {
            store(out, q * TILE_K, interleave(row(2 * q), row(2 * q + 1)));
        }
    }

    /// One step of K of column block `blk` of `B` from `rows` (≤ 32) row-major rows of `n`
    /// values (`src`): the on-demand form of [`pack_b_block`]'s untransposed case. Writes the
    /// step's `STEP` values of `out`.
    ///
    /// # Safety
    /// As [`pack_a_block`]; `src` holds `rows · n` values.
    #[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
    pub(crate) unsafe fn pack_b_step(
        src: &[f32],
        rows: usize,
        n: usize,
        blk: usize,
        out: &mut [u16],
    ) {
        debug_assert!(src.len() >= rows * n && out.len() >= STEP);
        let j0 = blk * BLOCK;
        let cols = BLOCK.min(n - j0);
        for half in 0..2 {
            let c0 = half * TILE_ROWS;
            let len = cols.saturating_sub(c0).min(TILE_ROWS);
            pack_b_half_step(
                src.as_ptr(),
                rows,
                n,
                j0 + c0,
                len,
                &mut out[half * TILE_ELEMS..][..TILE_ELEMS],
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::kernels::test_support::{skipped, values};

    const NO_AMX: &str = "no AMX with AVX-512 BF16 here";

    // The vector packing writes exactly what the scalar reference writes, for every layout and
    // edge (K past a tile, partial row and column blocks).
    #[test]
    fn vector_packing_matches_scalar_packing() {
        if !super::super::amx::available() {
            skipped(NO_AMX, "vector_packing_matches_scalar_packing");
            return;
        }
        for (rows, k) in [(1, 1), (17, 33), (32, 64), (45, 70), (70, 15)] {
            let x = values(rows * k, 7);
            let steps = k.div_ceil(TILE_K);
            for t in [Trans::No, Trans::Yes] {
                for blk in 0..rows.div_ceil(BLOCK) {
                    // Filled with garbage: the vector packing must write the padding too.
                    let mut want = vec![0xFFFFu16; steps * STEP];
                    let mut got = want.clone();
                    reference_pack_a(&x, t, rows, k, blk, &mut want);
                    // SAFETY: the CPU has the features (checked above).
                    unsafe { pack_a_block(&x, t, rows, k, blk, &mut got) };
                    assert_eq!(got, want, "A {t:?} {rows}x{k} block {blk}");
                    let (mut want, mut got) =
                        (vec![0xFFFFu16; steps * STEP], vec![0xFFFFu16; steps * STEP]);
                    reference_pack_b(&x, t, k, rows, blk, &mut want);
                    // SAFETY: as above.
                    unsafe { pack_b_block(&x, t, k, rows, blk, &mut got) };
                    assert_eq!(got, want, "B {t:?} {k}x{rows} block {blk}");
                }
            }
        }
    }

    // The on-demand step packing of `B` writes what the whole-matrix packing writes.
    #[test]
    fn step_packing_matches_block_packing() {
        if !super::super::amx::available() {
            skipped(NO_AMX, "step_packing_matches_block_packing");
            return;
        }
        for (k, n) in [(1, 1), (33, 17), (64, 70), (100, 32)] {
            let b = values(k * n, 9);
            let steps = k.div_ceil(TILE_K);
            for blk in 0..n.div_ceil(BLOCK) {
                let mut want = vec![0xFFFFu16; steps * STEP];
                // SAFETY: the CPU has the features (checked above).
                unsafe { pack_b_block(&b, Trans::No, k, n, blk, &mut want) };
                let mut got = vec![0xFFFFu16; steps * STEP];
                for s in 0..steps {
                    let rows = (k - s * TILE_K).min(TILE_K);
                    let src = &b[s * TILE_K * n..][..rows * n];
                    // SAFETY: as above.
                    unsafe { pack_b_step(src, rows, n, blk, &mut got[s * STEP..][..STEP]) };
                }
                assert_eq!(got, want, "{k}x{n} block {blk}");
            }
        }
    }
}
