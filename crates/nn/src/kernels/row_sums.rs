//! Sums along the last axis of row-major matrices, each row summed in its own order.
//!
//! A row's sum is a chain of dependent additions, `((0 + x₀) + x₁) + …`, which one row at a time
//! runs at the adder's latency (and, written as `out[r] += x`, at the store's). Eight rows side
//! by side keep eight independent chains in flight, each added in the same order as alone, so
//! the sums are the same bits as the plain loop's, on any number of threads.

use super::par_loop::{split_items, PAR_MIN};

/// Rows summed side by side.
const BLOCK: usize = 8;

/// `out[r] = Σ_k x[r·d + k]` for the `rows` rows of `x [rows, d]`, each summed from 0 in the
/// order `k = 0, 1, …`; in parallel over blocks of rows when large.
///
/// # Panics
/// If `x` does not hold `rows · d` values.
pub fn row_sums(x: &[f32], rows: usize, d: usize) -> Vec<f32> {
    assert_eq!(x.len(), rows * d, "row_sums: {rows} rows of {d}");
    let mut out = vec![0.0; rows];
    if d == 0 {
        return out;
    }
    if x.len() < PAR_MIN {
        sum_block_rows(x, d, &mut out);
    } else {
        // On one thread `split_items` runs the whole range on the caller.
        split_items(rows, BLOCK, &mut out, 1, |range, part| {
            sum_block_rows(&x[range.start * d..range.end * d], d, part)
        });
    }
    out
}

/// `out[r] = Σ_k x[r·d + k]` for the rows of `x`, [`BLOCK`] at a time.
fn sum_block_rows(x: &[f32], d: usize, out: &mut [f32]) {
    let mut blocks = x.chunks_exact(BLOCK * d);
    let mut sums = out.chunks_exact_mut(BLOCK);
    for (block, sums) in (&mut blocks).zip(&mut sums) {
        let rows: [&[f32]; BLOCK] = std::array::from_fn(|r| &block[r * d..][..d]);
        let mut acc = [0.0f32; BLOCK];
        #[allow(clippy::needless_range_loop)] // `k` indexes the eight rows at once
        for k in 0..d {
            for r in 0..BLOCK {
                acc[r] += rows[r][k];
            }
        }
        sums.copy_from_slice(&acc);
    }
    for (row, s) in blocks
        .remainder()
        .chunks_exact(d)
        .zip(sums.into_remainder())
    {
        let mut acc = 0.0f32;
        for &v in row {
            acc += v;
        }
        *s = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row's sum is the plain in-order loop's, bit for bit, for row counts around the
    /// block size and sizes above the parallel threshold, whole and split into two parts.
    #[test]
    fn sums_are_the_in_order_loop_bit_for_bit() {
        let mut seed = 1u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            // Magnitudes over six decades, so the order of the additions matters.
            ((seed >> 8) as f32 / (1 << 24) as f32 - 0.5) * 10f32.powi((seed % 7) as i32 - 3)
        };
        for (rows, d) in [
            (1, 5),
            (7, 3),
            (8, 1),
            (9, 33),
            (17, 4096),
            (40, 2000),
            (3, 0),
        ] {
            let x: Vec<f32> = (0..rows * d).map(|_| next()).collect();
            let want: Vec<f32> = (0..rows)
                .map(|r| {
                    let mut s = 0.0f32;
                    for &v in &x[r * d..(r + 1) * d] {
                        s += v;
                    }
                    s
                })
                .collect();
            let same = |got: &[f32]| {
                got.iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            };
            let got = row_sums(&x, rows, d);
            assert!(got.len() == rows && same(&got), "{rows}x{d}");
            // The parts a split over threads sums: blocks of whole rows, from any block boundary.
            if d > 0 && rows > BLOCK {
                let mut parts = vec![0.0; rows];
                let (head, tail) = parts.split_at_mut(BLOCK);
                sum_block_rows(&x[..BLOCK * d], d, head);
                sum_block_rows(&x[BLOCK * d..], d, tail);
                assert!(same(&parts), "{rows}x{d} in two parts");
            }
        }
    }
}
