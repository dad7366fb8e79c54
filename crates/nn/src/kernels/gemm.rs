//! Row-major GEMM on faer: `C = beta·C + A·B` with optional transposes.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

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
    matmul(cm, beta, am, bm, 1.0f32, par);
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

    #[test]
    fn all_transpose_combinations_match_naive() {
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
}
