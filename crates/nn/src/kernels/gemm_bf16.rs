//! `C (m×n) = [C +] op(A)·op(B)` with bf16 products and f32 accumulation on AMX tiles.
//!
//! Both operands are rounded to bf16 (nearest, ties to even) while they are packed into tile
//! order ([`super::bf16_pack`]); `C` and the accumulation stay f32 (DreamerV3's
//! `compute_dtype: bfloat16` keeps f32 master weights in the same way). Each 32×32 block of `C`
//! is computed by one thread, in one fixed order along K, so results do not depend on the thread
//! count.
//!
//! Besides stored matrices, an operand can be a [`Source::Rows`] generator: the convolutions
//! unfold image patches straight into the packing, a block at a time, instead of writing a
//! column matrix first.
//!
//! Error bound, per element: `|C − C_exact| ≤ (2u + u² + k·2⁻²⁴)·Σ_p |a_ip|·|b_pj|` with the bf16
//! unit roundoff `u = 2⁻⁸` (each operand rounded once; the products are exact in f32 and summed in
//! f32).

use rayon::prelude::*;

use super::amx::{Tiles, TILE_K};
use super::bf16_pack::{pack_a_block, pack_b_block, pack_b_step, BLOCK, STEP};
use super::gemm::Trans;

/// Column blocks of `B` per cache block: 256 columns × K stay in L2 while every row block of `A`
/// passes over them.
const COL_BLOCKS_PER_CHUNK: usize = 8;
/// Matrices with fewer elements are packed on the calling thread.
const PAR_PACK_MIN: usize = 1 << 16;
/// Steps of K per cache block: a 32×256 slice of a row block of `A` (16 KiB of bf16) stays in L1
/// while it meets every column block of a chunk, whose slices (8 × 16 KiB) stay in L2.
const STEPS_PER_SLICE: usize = 8;

thread_local! {
    /// Packing buffers, kept between calls so that large products do not page-fault fresh memory
    /// every time. Taken out while in use (a nested call on the same thread gets a fresh one).
    static A_BUF: std::cell::Cell<Vec<u16>> = const { std::cell::Cell::new(Vec::new()) };
    static B_BUF: std::cell::Cell<Vec<u16>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Writes rows `first..first + out.len() / width` of an operand into `out`, row-major.
pub(crate) type RowFill<'a> = &'a (dyn Fn(usize, &mut [f32]) + Sync);

/// Where an operand's values come from.
#[derive(Clone, Copy)]
pub(crate) enum Source<'a> {
    /// A stored row-major matrix, used as stored or transposed (as in [`super::gemm::gemm`]).
    Matrix(&'a [f32], Trans),
    /// Rows produced on demand: the rows of `op(A)` (`k` values each), or of `op(B)` (`n` values
    /// each, one per step along K).
    Rows(RowFill<'a>),
}

/// A pointer that may cross threads: the blocks of `C` the workers write are disjoint.
#[derive(Clone, Copy)]
struct SharedC(*mut f32);
// SAFETY: every worker writes only its own blocks of C (see `product`).
unsafe impl Send for SharedC {}
unsafe impl Sync for SharedC {}

/// The shape of one product, as the workers see it.
#[derive(Clone, Copy)]
struct Dims {
    m: usize,
    n: usize,
    steps: usize,
    col_blocks: usize,
    accumulate: bool,
}

/// Computes `C (m×n) = [C +] op(A)·op(B)` on AMX, with the layout conventions of
/// [`super::gemm::gemm`], on up to `threads` threads.
///
/// # Safety
/// [`super::amx::available`] must have returned true. The slice lengths must match the
/// dimensions (checked by the caller), and `m, k, n ≥ 1`.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gemm_bf16(
    c: &mut [f32],
    a: &[f32],
    ta: Trans,
    b: &[f32],
    tb: Trans,
    m: usize,
    k: usize,
    n: usize,
    accumulate: bool,
    threads: usize,
) {
    let (a, b) = (Source::Matrix(a, ta), Source::Matrix(b, tb));
    product(c, accumulate, a, b, m, k, n, threads);
}

/// Computes `C (m×n) = [C +] op(A)·op(B)` (`m×k` times `k×n`), `C` row-major, on up to
/// `threads` threads.
///
/// Work is split by row blocks of `A` where there are enough of them (each worker packs its own
/// rows), else by chunks of columns of `B` (`A` packed first, shared).
///
/// # Safety
/// [`super::amx::available`] must have returned true; `C` and stored operands have the lengths
/// of their dimensions, generators fill the rows asked for; `m, k, n ≥ 1`.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn product(
    c: &mut [f32],
    accumulate: bool,
    a: Source<'_>,
    b: Source<'_>,
    m: usize,
    k: usize,
    n: usize,
    threads: usize,
) {
    let steps = k.div_ceil(TILE_K);
    let (row_blocks, col_blocks) = (m.div_ceil(BLOCK), n.div_ceil(BLOCK));
    let chunks = col_blocks.div_ceil(COL_BLOCKS_PER_CHUNK);
    let block_len = steps * STEP;
    debug_assert_eq!(c.len(), m * n);
    let threads = threads.max(1);
    let dims = Dims {
        m,
        n,
        steps,
        col_blocks,
        accumulate,
    };
    // Packs row block `blk` of op(A); `scratch` holds a generator's f32 rows.
    let pack_a = |blk: usize, out: &mut [u16], scratch: &mut Vec<f32>| match a {
        // SAFETY (both arms): AVX-512 BF16 is part of `amx::available`.
        Source::Matrix(x, t) => unsafe { pack_a_block(x, t, m, k, blk, out) },
        Source::Rows(fill) => {
            let rows = BLOCK.min(m - blk * BLOCK);
            scratch.resize(rows * k, 0.0);
            fill(blk * BLOCK, scratch);
            unsafe { pack_a_block(scratch, Trans::No, rows, k, 0, out) }
        }
    };

    let mut b_pack = B_BUF.take();
    match b {
        Source::Matrix(x, t) => {
            let parallel = threads > 1 && k * n >= PAR_PACK_MIN;
            // SAFETY: as above.
            pack(
                &mut b_pack,
                col_blocks,
                block_len,
                parallel,
                |blk, out| unsafe { pack_b_block(x, t, k, n, blk, out) },
            );
        }
        Source::Rows(fill) => {
            // One step of K at a time: its 32 rows, generated once, go into every column block.
            b_pack.resize(col_blocks * block_len, 0);
            let mut rows_buf = vec![0.0; TILE_K * n];
            for s in 0..steps {
                let rows = (k - s * TILE_K).min(TILE_K);
                fill(s * TILE_K, &mut rows_buf[..rows * n]);
                for cb in 0..col_blocks {
                    let out = &mut b_pack[cb * block_len + s * STEP..][..STEP];
                    // SAFETY: as above.
                    unsafe { pack_b_step(&rows_buf, rows, n, cb, out) };
                }
            }
        }
    }
    super::vzeroupper::clear_upper_state();
    let b_ptr = b_pack.as_ptr() as usize;

    let shared = SharedC(c.as_mut_ptr());
    if row_blocks >= 2 * threads {
        let workers = threads.clamp(1, row_blocks);
        let per = row_blocks.div_ceil(workers);
        let run = |w: usize| {
            let rbs = w * per..((w + 1) * per).min(row_blocks);
            let mut a_pack = A_BUF.take();
            a_pack.resize(rbs.len() * block_len, 0);
            let mut scratch = Vec::new();
            for (i, out) in a_pack.chunks_mut(block_len).enumerate() {
                pack_a(rbs.start + i, out, &mut scratch);
            }
            super::vzeroupper::clear_upper_state();
            // SAFETY: as above; this worker alone writes these row blocks.
            unsafe {
                compute(
                    &a_pack,
                    rbs.clone(),
                    rbs.start,
                    b_ptr as *const u16,
                    0..chunks,
                    dims,
                    shared,
                )
            };
            A_BUF.set(a_pack);
        };
        if workers == 1 {
            run(0);
        } else {
            (0..workers).into_par_iter().for_each(run);
        }
    } else {
        let mut a_pack = A_BUF.take();
        let parallel = threads > 1 && m * k >= PAR_PACK_MIN;
        pack(&mut a_pack, row_blocks, block_len, parallel, |blk, out| {
            pack_a(blk, out, &mut Vec::new())
        });
        super::vzeroupper::clear_upper_state();
        let workers = threads.clamp(1, chunks);
        let per = chunks.div_ceil(workers);
        let run = |w: usize| {
            let cs = w * per..((w + 1) * per).min(chunks);
            // SAFETY: as above; this worker alone writes these column chunks.
            unsafe {
                compute(
                    &a_pack,
                    0..row_blocks,
                    0,
                    b_ptr as *const u16,
                    cs,
                    dims,
                    shared,
                )
            };
        };
        if workers == 1 {
            run(0);
        } else {
            (0..workers).into_par_iter().for_each(run);
        }
        A_BUF.set(a_pack);
    }
    B_BUF.set(b_pack);
}

/// Computes the blocks of `C` in row blocks `rbs` and column chunks `chunks`, from `a_pack`
/// (holding row blocks from `rb0` on) and `b_pack` (all column blocks).
///
/// # Safety
/// AMX is available; the packed buffers hold the blocks named; `c` is the caller's `m×n`
/// matrix, of which no other thread writes these blocks.
unsafe fn compute(
    a_pack: &[u16],
    rbs: std::ops::Range<usize>,
    rb0: usize,
    b_pack: *const u16,
    chunks: std::ops::Range<usize>,
    d: Dims,
    c: SharedC,
) {
    let tiles = Tiles::new();
    let mut stage = vec![0f32; COL_BLOCKS_PER_CHUNK * BLOCK * BLOCK];
    let block_len = d.steps * STEP;
    for chunk in chunks {
        let cbs =
            chunk * COL_BLOCKS_PER_CHUNK..((chunk + 1) * COL_BLOCKS_PER_CHUNK).min(d.col_blocks);
        for rb in rbs.clone() {
            let i0 = rb * BLOCK;
            let rows = BLOCK.min(d.m - i0);
            let a_blk = a_pack.as_ptr().add((rb - rb0) * block_len);
            let cols = |cb: usize| BLOCK.min(d.n - cb * BLOCK);
            let c_at = |cb: usize| c.0.add(i0 * d.n + cb * BLOCK);
            // An edge block of C goes through a full 32×32 buffer.
            let edge = |cb: usize| rows < BLOCK || cols(cb) < BLOCK;
            let stage_at = |slot: usize| slot * BLOCK * BLOCK;
            if d.accumulate {
                for (slot, cb) in cbs.clone().enumerate().filter(|&(_, cb)| edge(cb)) {
                    for r in 0..rows {
                        let dst = stage.as_mut_ptr().add(stage_at(slot) + r * BLOCK);
                        std::ptr::copy_nonoverlapping(c_at(cb).add(r * d.n), dst, cols(cb));
                    }
                }
            }
            let mut s0 = 0;
            while s0 < d.steps {
                let len = STEPS_PER_SLICE.min(d.steps - s0);
                let acc = d.accumulate || s0 > 0;
                for (slot, cb) in cbs.clone().enumerate() {
                    let a_s = a_blk.add(s0 * STEP);
                    let b_s = b_pack.add(cb * block_len + s0 * STEP);
                    if edge(cb) {
                        let dst = stage.as_mut_ptr().add(stage_at(slot));
                        tiles.block(a_s, b_s, len, dst, BLOCK * 4, acc);
                    } else {
                        tiles.block(a_s, b_s, len, c_at(cb), d.n * 4, acc);
                    }
                }
                s0 += len;
            }
            for (slot, cb) in cbs.clone().enumerate().filter(|&(_, cb)| edge(cb)) {
                for r in 0..rows {
                    let src = stage.as_ptr().add(stage_at(slot) + r * BLOCK);
                    std::ptr::copy_nonoverlapping(src, c_at(cb).add(r * d.n), cols(cb));
                }
            }
        }
    }
    drop(tiles);
}

/// Packs `blocks` blocks of `block_len` bf16 values each into `out` with `fill(block, out)`
/// (which writes every value of its block), in parallel when `parallel`.
fn pack(
    out: &mut Vec<u16>,
    blocks: usize,
    block_len: usize,
    parallel: bool,
    fill: impl Fn(usize, &mut [u16]) + Sync,
) {
    out.resize(blocks * block_len, 0);
    if parallel {
        out.par_chunks_mut(block_len)
            .enumerate()
            .for_each(|(blk, o)| {
                super::vzeroupper::clear_upper_state();
                fill(blk, o)
            });
    } else {
        out.chunks_mut(block_len)
            .enumerate()
            .for_each(|(blk, o)| fill(blk, o));
    }
    super::vzeroupper::clear_upper_state();
}

#[cfg(test)]
mod tests {
    use super::super::amx::{self, from_bf16, to_bf16};
    use super::*;

    use crate::kernels::test_support::{skipped, values};

    /// op(X)[i][j] of a row-major matrix stored `rows×cols` (or transposed).
    fn get(x: &[f32], t: Trans, i: usize, j: usize, rows: usize, cols: usize) -> f64 {
        match t {
            Trans::No => x[i * cols + j] as f64,
            Trans::Yes => x[j * rows + i] as f64,
        }
    }

    // Against an f64 product of the same operands, within the bound in the module docs, for
    // shapes with every kind of edge: one row, sizes below and just above a tile, K not a
    // multiple of 32, every transpose, with and without accumulation, on 1 and 3 threads.
    #[test]
    fn bf16_gemm_matches_f64_within_the_bf16_bound() {
        if !amx::available() {
            skipped(
                "no AMX tiles on this CPU or kernel",
                "bf16_gemm_matches_f64_within_the_bf16_bound",
            );
            return;
        }
        let shapes = [
            (1, 1, 1),
            (1, 200, 600),
            (16, 32, 16),
            (31, 33, 17),
            (32, 64, 32),
            (33, 31, 65),
            (47, 100, 3),
            (64, 7, 129),
            (130, 257, 300),
            (512, 230, 400),
        ];
        let u = 2f64.powi(-8);
        for (m, k, n) in shapes {
            for ta in [Trans::No, Trans::Yes] {
                for tb in [Trans::No, Trans::Yes] {
                    for (accumulate, threads) in [(false, 1), (true, 3)] {
                        let a = values(m * k, 1);
                        let b = values(k * n, 2);
                        let c0 = values(m * n, 3);
                        let mut c = c0.clone();
                        // SAFETY: AMX is available; lengths match; sizes ≥ 1.
                        unsafe { gemm_bf16(&mut c, &a, ta, &b, tb, m, k, n, accumulate, threads) };
                        for i in 0..m {
                            for j in 0..n {
                                let (mut exact, mut abs) = (0.0f64, 0.0f64);
                                for p in 0..k {
                                    let (x, y) = (get(&a, ta, i, p, m, k), get(&b, tb, p, j, k, n));
                                    exact += x * y;
                                    abs += (x * y).abs();
                                }
                                let base = if accumulate {
                                    c0[i * n + j] as f64
                                } else {
                                    0.0
                                };
                                let bound = (2.0 * u + u * u + k as f64 * 2f64.powi(-24)) * abs
                                    + 2f64.powi(-24) * (base.abs() + exact.abs());
                                let err = (c[i * n + j] as f64 - base - exact).abs();
                                assert!(
                                    err <= bound,
                                    "{m}x{k}x{n} {ta:?} {tb:?} acc {accumulate}: C[{i}][{j}] off by {err:e} > {bound:e}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    // bf16 operands multiply exactly in f32: with inputs already on the bf16 grid and small
    // integer-valued sums, the result is exact, which pins the packing (any misplaced value
    // changes an element).
    #[test]
    fn bf16_gemm_is_exact_on_bf16_integers() {
        if !amx::available() {
            skipped(
                "no AMX tiles on this CPU or kernel",
                "bf16_gemm_is_exact_on_bf16_integers",
            );
            return;
        }
        let (m, k, n) = (45, 70, 37);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7) % 11) as f32 - 5.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5) % 13) as f32 - 6.0).collect();
        let mut want = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                want[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
        for (aa, ta) in [(&a, Trans::No), (&at, Trans::Yes)] {
            for (bb, tb) in [(&b, Trans::No), (&bt, Trans::Yes)] {
                let mut c = vec![f32::NAN; m * n];
                // SAFETY: as above.
                unsafe { gemm_bf16(&mut c, aa, ta, bb, tb, m, k, n, false, 2) };
                assert_eq!(c, want, "{ta:?} {tb:?}");
            }
        }
        assert_eq!(from_bf16(to_bf16(3.0)), 3.0);
    }

    // Each block has one owner and one summation order: any thread count gives the same bits.
    #[test]
    fn bf16_gemm_does_not_depend_on_the_thread_count() {
        if !amx::available() {
            skipped(
                "no AMX tiles on this CPU or kernel",
                "bf16_gemm_does_not_depend_on_the_thread_count",
            );
            return;
        }
        // Split by row blocks (300 rows) and by column chunks (40 rows, 600 columns), K in
        // several cache slices (600).
        for (m, k, n) in [(300, 129, 270), (40, 600, 600)] {
            let (a, b) = (values(m * k, 4), values(k * n, 5));
            let run = |threads| {
                let mut c = vec![0.0; m * n];
                // SAFETY: as above.
                unsafe {
                    gemm_bf16(
                        &mut c,
                        &a,
                        Trans::Yes,
                        &b,
                        Trans::No,
                        m,
                        k,
                        n,
                        false,
                        threads,
                    )
                };
                c
            };
            let one = run(1);
            assert_eq!(one, run(2), "{m}x{k}x{n}");
            assert_eq!(one, run(4), "{m}x{k}x{n}");
        }
    }

    // Generated operands give what stored matrices give, bit for bit: the same values are
    // packed and summed in the same order.
    #[test]
    fn generated_rows_match_stored_matrices() {
        if !amx::available() {
            skipped(
                "no AMX tiles on this CPU or kernel",
                "generated_rows_match_stored_matrices",
            );
            return;
        }
        for (m, k, n) in [(1, 1, 1), (45, 70, 37), (64, 300, 96)] {
            let (a, b) = (values(m * k, 11), values(k * n, 12));
            let mut want = vec![0.0; m * n];
            // SAFETY: AMX is available; lengths match.
            unsafe { gemm_bf16(&mut want, &a, Trans::No, &b, Trans::No, m, k, n, false, 1) };
            let fa =
                |first: usize, out: &mut [f32]| out.copy_from_slice(&a[first * k..][..out.len()]);
            let fb =
                |first: usize, out: &mut [f32]| out.copy_from_slice(&b[first * n..][..out.len()]);
            for threads in [1, 2] {
                let mut got = vec![f32::NAN; m * n];
                // SAFETY: as above; the generators fill the rows asked for.
                unsafe {
                    product(
                        &mut got,
                        false,
                        Source::Rows(&fa),
                        Source::Rows(&fb),
                        m,
                        k,
                        n,
                        threads,
                    )
                };
                assert_eq!(got, want, "{m}x{k}x{n}, {threads} threads");
            }
        }
    }
}
