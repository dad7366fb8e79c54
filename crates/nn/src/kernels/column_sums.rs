//! Column sums of row-major matrices: the gradients of broadcast biases.

use super::simd::widest;

/// Column sums of `g` viewed as `[rows, width]`.
pub fn sum_rows(g: &[f32], width: usize) -> Vec<f32> {
    column_sums(g, None, width)
}

/// Column sums of `g` viewed as `[rows, width]`, of `g ⊙ [y > 0]` with a mask `y`. A narrow
/// matrix is summed as blocks of `r` rows side by side (`r·width ≥ 16` lanes), whose `r` partial
/// sums are folded at the end: the loop vectorises even for one channel. The order of the sums
/// depends only on the shape.
pub fn column_sums(g: &[f32], mask: Option<&[f32]>, width: usize) -> Vec<f32> {
    let width = width.max(1);
    let wide = width * 16usize.div_ceil(width);
    let full = g.len() / wide * wide;
    let mut acc = vec![0.0; wide];
    let add_rows = |acc: &mut [f32], g: &[f32], mask: Option<&[f32]>, w: usize| match mask {
        None => {
            for row in g.chunks_exact(w) {
                for (a, &v) in acc.iter_mut().zip(row) {
                    *a += v;
                }
            }
        }
        Some(y) => {
            for (row, yr) in g.chunks_exact(w).zip(y.chunks_exact(w)) {
                for ((a, &v), &y) in acc.iter_mut().zip(row).zip(yr) {
                    *a += if y > 0.0 { v } else { 0.0 };
                }
            }
        }
    };
    widest(
        #[inline(always)]
        || add_rows(&mut acc, &g[..full], mask.map(|y| &y[..full]), wide),
    );
    let mut sums = vec![0.0; width];
    for part in acc.chunks_exact(width) {
        for (s, &p) in sums.iter_mut().zip(part) {
            *s += p;
        }
    }
    add_rows(&mut sums, &g[full..], mask.map(|y| &y[full..]), width);
    sums
}
