//! Deterministic parallel loops over fixed-size chunks.
//!
//! Chunk boundaries depend only on the data size, so each element is computed by the same code path
//! whatever the scheduling; with element-independent work the result is identical for any thread
//! count.

use super::simd::widest;

/// Below this many elements loops run on the calling thread.
pub const PAR_MIN: usize = 1 << 16;
const CHUNK: usize = 1 << 14;

/// Fills `out[i] = f(i)` chunk by chunk, in parallel when large, each chunk compiled for the
/// widest vector extension (see [`widest`]).
pub fn fill_indexed(out: &mut [f32], f: impl Fn(usize, &mut [f32]) + Sync) {
    if out.len() < PAR_MIN || crate::threads::threads() == 1 {
        widest(
            #[inline(always)]
            || f(0, out),
        );
    } else {
        // Whole chunks per part: each element is computed by the same code on any split.
        let n = out.len();
        let parts = crate::threads::threads().min(n.div_ceil(CHUNK));
        let per = n.div_ceil(CHUNK).div_ceil(parts) * CHUNK;
        crate::threads::map_parts(out.chunks_mut(per).collect(), |part, part_out| {
            for (c, chunk) in part_out.chunks_mut(CHUNK).enumerate() {
                widest(
                    #[inline(always)]
                    || f(part * per + c * CHUNK, chunk),
                )
            }
        });
    }
}

/// Maps `x` to a new vector elementwise, in parallel when large.
pub fn map(x: &[f32], f: impl Fn(f32) -> f32 + Sync) -> Vec<f32> {
    let mut out = vec![0.0; x.len()];
    fill_indexed(
        &mut out,
        #[inline(always)]
        |start, chunk| {
            let n = chunk.len();
            for (o, &v) in chunk.iter_mut().zip(&x[start..start + n]) {
                *o = f(v);
            }
        },
    );
    out
}

/// Combines `a` and `b` elementwise into a new vector, in parallel when large.
pub fn zip(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32 + Sync) -> Vec<f32> {
    debug_assert_eq!(a.len(), b.len());
    let mut out = vec![0.0; a.len()];
    fill_indexed(
        &mut out,
        #[inline(always)]
        |start, chunk| {
            let n = chunk.len();
            for ((o, &x), &y) in chunk
                .iter_mut()
                .zip(&a[start..start + n])
                .zip(&b[start..start + n])
            {
                *o = f(x, y);
            }
        },
    );
    out
}

/// Splits `n_items` into at most [`crate::threads::threads`] contiguous ranges whose starts are
/// multiples of `align`, and runs `f(range, out_part)` on each in parallel, where `out_part` is
/// the part of `out` holding those items (`out_per_item` values each; pass an empty `out` and 0
/// for none). Returns the results in range order, so a reduction over them is deterministic for
/// a given thread count. With one range, `f` runs on the calling thread.
pub fn split_items<R: Send>(
    n_items: usize,
    align: usize,
    out: &mut [f32],
    out_per_item: usize,
    f: impl Fn(std::ops::Range<usize>, &mut [f32]) -> R + Sync,
) -> Vec<R> {
    let align = align.max(1);
    let n_blocks = n_items.div_ceil(align);
    let workers = crate::threads::threads().min(n_blocks).max(1);
    let per_worker = n_blocks.div_ceil(workers) * align;
    if workers == 1 {
        return vec![f(0..n_items, out)];
    }
    let mut parts: Vec<(std::ops::Range<usize>, &mut [f32])> = Vec::with_capacity(workers);
    let mut rest = out;
    let mut start = 0;
    while start < n_items {
        let end = (start + per_worker).min(n_items);
        let take = if out_per_item == 0 {
            0
        } else {
            (end - start) * out_per_item
        };
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(take);
        parts.push((start..end, head));
        rest = tail;
        start = end;
    }
    // The helpers run their parts in the caller's compute mode (`run_parts`).
    crate::threads::map_parts(parts, |_, (r, o)| f(r, o))
}
