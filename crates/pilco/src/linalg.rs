//! Small dense linear algebra over any [`Scalar`]: a row-major matrix, Cholesky and LU with
//! partial pivoting. PILCO's matrices are tiny (state–action dimension ≤ ~10) or moderately sized
//! kernel matrices (N ≤ ~1500), and the rollout needs every operation over dual numbers too, which
//! is why this is written here rather than taken from a BLAS-backed crate.

use crate::error::{PilcoError, Result};
use crate::scalar::Scalar;
use std::ops::{Index, IndexMut};

/// A dense row-major matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Mat<T> {
    rows: usize,
    cols: usize,
    data: Vec<T>,
}

impl<T: Scalar> Mat<T> {
    /// A `rows × cols` matrix of zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![T::zero(); rows * cols],
        }
    }

    /// The `n × n` identity.
    pub fn identity(n: usize) -> Self {
        let mut m = Self::zeros(n, n);
        for i in 0..n {
            m[(i, i)] = T::one();
        }
        m
    }

    /// A matrix from row-major data; errors when `data.len() != rows * cols`.
    pub fn from_row_major(rows: usize, cols: usize, data: Vec<T>) -> Result<Self> {
        if data.len() != rows * cols {
            return Err(PilcoError::dim(
                "matrix data length (rows*cols)",
                rows * cols,
                data.len(),
            ));
        }
        Ok(Self { rows, cols, data })
    }

    /// A matrix from equal-length rows; errors on ragged rows.
    pub fn from_rows(rows: &[Vec<T>]) -> Result<Self> {
        let cols = rows.first().map_or(0, Vec::len);
        let mut data = Vec::with_capacity(rows.len() * cols);
        for row in rows {
            if row.len() != cols {
                return Err(PilcoError::dim("matrix row length", cols, row.len()));
            }
            data.extend_from_slice(row);
        }
        Ok(Self {
            rows: rows.len(),
            cols,
            data,
        })
    }

    /// A diagonal matrix.
    pub fn diag(values: &[T]) -> Self {
        let mut m = Self::zeros(values.len(), values.len());
        for (i, &v) in values.iter().enumerate() {
            m[(i, i)] = v;
        }
        m
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The entry at row `i`, column `j`, or `None` outside the matrix.
    pub fn get(&self, i: usize, j: usize) -> Option<T> {
        (i < self.rows && j < self.cols).then(|| self.data[i * self.cols + j])
    }

    /// Row `i` as a slice. Panics when `i ≥ rows`, like slice indexing (as does `m[(i, j)]`
    /// outside the matrix); [`Mat::get`] is the checked read.
    pub fn row(&self, i: usize) -> &[T] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The row-major data.
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// The transpose.
    pub fn transpose(&self) -> Self {
        let mut t = Self::zeros(self.cols, self.rows);
        for i in 0..self.rows {
            for j in 0..self.cols {
                t[(j, i)] = self[(i, j)];
            }
        }
        t
    }

    /// Errors unless the matrix is `rows × cols`; `what` names it in the error.
    pub fn check_shape(&self, what: &str, rows: usize, cols: usize) -> Result<()> {
        if self.rows != rows {
            return Err(PilcoError::dim(format!("{what} rows"), rows, self.rows));
        }
        if self.cols != cols {
            return Err(PilcoError::dim(format!("{what} columns"), cols, self.cols));
        }
        Ok(())
    }

    /// `self · rhs`; the caller guarantees `self.cols == rhs.rows` (internal use).
    pub(crate) fn mul(&self, rhs: &Self) -> Self {
        let mut out = Self::zeros(self.rows, rhs.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let a = self[(i, k)];
                for j in 0..rhs.cols {
                    out.data[i * rhs.cols + j] += a * rhs.data[k * rhs.cols + j];
                }
            }
        }
        out
    }

    /// `self · v`.
    pub(crate) fn mul_vec(&self, v: &[T]) -> Vec<T> {
        (0..self.rows).map(|i| dot(self.row(i), v)).collect()
    }

    /// `self + rhs` (same shape, internal use).
    pub(crate) fn add(&self, rhs: &Self) -> Self {
        let data = self
            .data
            .iter()
            .zip(&rhs.data)
            .map(|(&a, &b)| a + b)
            .collect();
        Self {
            rows: self.rows,
            cols: self.cols,
            data,
        }
    }

    /// `(self + selfᵀ) / 2`: removes the rounding asymmetry of covariance products.
    pub(crate) fn symmetrized(&self) -> Self {
        let mut out = self.clone();
        for i in 0..self.rows {
            for j in 0..i {
                let v = (self[(i, j)] + self[(j, i)]) * 0.5;
                out[(i, j)] = v;
                out[(j, i)] = v;
            }
        }
        out
    }

    /// The sub-matrix of rows `r0..r1` and columns `c0..c1`.
    pub(crate) fn block(&self, r0: usize, r1: usize, c0: usize, c1: usize) -> Self {
        let mut out = Self::zeros(r1 - r0, c1 - c0);
        for i in r0..r1 {
            for j in c0..c1 {
                out[(i - r0, j - c0)] = self[(i, j)];
            }
        }
        out
    }
}

impl Mat<f64> {
    /// The same matrix over another scalar type (as constants).
    pub fn lift<T: Scalar>(&self) -> Mat<T> {
        Mat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(|&v| T::cst(v)).collect(),
        }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.data.iter().all(|v| v.is_finite())
    }
}

impl<T> Index<(usize, usize)> for Mat<T> {
    type Output = T;
    fn index(&self, (i, j): (usize, usize)) -> &T {
        &self.data[i * self.cols + j]
    }
}

impl<T> IndexMut<(usize, usize)> for Mat<T> {
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut T {
        &mut self.data[i * self.cols + j]
    }
}

/// Σ aᵢ bᵢ.
pub(crate) fn dot<T: Scalar>(a: &[T], b: &[T]) -> T {
    let mut s = T::zero();
    for (&x, &y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

/// The lower Cholesky factor L of a symmetric positive-definite `a` (A = L Lᵀ).
pub(crate) fn cholesky<T: Scalar>(a: &Mat<T>, what: &str) -> Result<Mat<T>> {
    let n = a.rows;
    if a.cols != n {
        return Err(PilcoError::dim(
            format!("{what} (square) columns"),
            n,
            a.cols,
        ));
    }
    let mut l = Mat::zeros(n, n);
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        // NaN counts as failure too, so a poisoned matrix never factorises.
        if d.re().is_nan() || d.re() <= 0.0 {
            return Err(PilcoError::NotPositiveDefinite {
                what: what.to_string(),
                pivot: j,
            });
        }
        let djj = d.sqrt();
        l[(j, j)] = djj;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / djj;
        }
    }
    Ok(l)
}

/// Solves L Lᵀ X = B given the lower Cholesky factor L.
pub(crate) fn cholesky_solve<T: Scalar>(l: &Mat<T>, b: &Mat<T>) -> Mat<T> {
    lower_transpose_solve(l, &lower_solve(l, b))
}

/// Solves L X = B for lower-triangular L (forward substitution).
pub(crate) fn lower_solve<T: Scalar>(l: &Mat<T>, b: &Mat<T>) -> Mat<T> {
    let n = l.rows;
    let mut x = b.clone();
    for c in 0..b.cols {
        for i in 0..n {
            let mut s = x[(i, c)];
            for k in 0..i {
                s -= l[(i, k)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
    }
    x
}

/// Solves Lᵀ X = B for lower-triangular L (backward substitution).
pub(crate) fn lower_transpose_solve<T: Scalar>(l: &Mat<T>, b: &Mat<T>) -> Mat<T> {
    let n = l.rows;
    let mut x = b.clone();
    for c in 0..b.cols {
        for i in (0..n).rev() {
            let mut s = x[(i, c)];
            for k in i + 1..n {
                s -= l[(k, i)] * x[(k, c)];
            }
            x[(i, c)] = s / l[(i, i)];
        }
    }
    x
}

/// log det A = 2 Σ log Lᵢᵢ from the Cholesky factor.
pub(crate) fn cholesky_logdet<T: Scalar>(l: &Mat<T>) -> T {
    let mut s = T::zero();
    for i in 0..l.rows {
        s += l[(i, i)].ln();
    }
    s * 2.0
}

/// An LU factorisation with partial pivoting, P A = L U, for the non-symmetric small systems of
/// moment matching (e.g. R = S(Λₐ⁻¹+Λ_b⁻¹) + I).
pub(crate) struct Lu<T> {
    lu: Mat<T>,
    perm: Vec<usize>,
    sign: f64,
}

impl<T: Scalar> Lu<T> {
    /// Factorises square `a`; errors on a zero pivot.
    pub(crate) fn new(a: &Mat<T>, what: &str) -> Result<Self> {
        let n = a.rows;
        if a.cols != n {
            return Err(PilcoError::dim(
                format!("{what} (square) columns"),
                n,
                a.cols,
            ));
        }
        let mut lu = a.clone();
        let mut perm: Vec<usize> = (0..n).collect();
        let mut sign = 1.0;
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| lu[(i, k)].re().abs().total_cmp(&lu[(j, k)].re().abs()))
                .unwrap_or(k);
            if lu[(p, k)].re() == 0.0 || !lu[(p, k)].re().is_finite() {
                return Err(PilcoError::Singular {
                    what: what.to_string(),
                });
            }
            if p != k {
                for j in 0..n {
                    let t = lu[(k, j)];
                    lu[(k, j)] = lu[(p, j)];
                    lu[(p, j)] = t;
                }
                perm.swap(k, p);
                sign = -sign;
            }
            let pivot = lu[(k, k)];
            for i in k + 1..n {
                let f = lu[(i, k)] / pivot;
                lu[(i, k)] = f;
                for j in k + 1..n {
                    let u = lu[(k, j)];
                    lu[(i, j)] -= f * u;
                }
            }
        }
        Ok(Self { lu, perm, sign })
    }

    /// det A.
    pub(crate) fn det(&self) -> T {
        let mut d = T::cst(self.sign);
        for i in 0..self.lu.rows {
            d *= self.lu[(i, i)];
        }
        d
    }

    /// Solves A X = B.
    pub(crate) fn solve(&self, b: &Mat<T>) -> Mat<T> {
        let n = self.lu.rows;
        let mut x = Mat::zeros(n, b.cols);
        for c in 0..b.cols {
            for i in 0..n {
                let mut s = b[(self.perm[i], c)];
                for k in 0..i {
                    s -= self.lu[(i, k)] * x[(k, c)];
                }
                x[(i, c)] = s;
            }
            for i in (0..n).rev() {
                let mut s = x[(i, c)];
                for k in i + 1..n {
                    s -= self.lu[(i, k)] * x[(k, c)];
                }
                x[(i, c)] = s / self.lu[(i, i)];
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd3() -> Mat<f64> {
        Mat::from_rows(&[
            vec![4.0, 1.0, 0.5],
            vec![1.0, 3.0, 0.2],
            vec![0.5, 0.2, 2.0],
        ])
        .unwrap()
    }

    /// Cholesky and LU solves reproduce the right-hand side, and both determinants agree.
    #[test]
    fn cholesky_and_lu_solve_and_agree_on_determinant() {
        let a = spd3();
        let b = Mat::from_rows(&[vec![1.0, 0.0], vec![2.0, 1.0], vec![-1.0, 3.0]]).unwrap();
        let l = cholesky(&a, "A").unwrap();
        let x = cholesky_solve(&l, &b);
        let lu = Lu::new(&a, "A").unwrap();
        let y = lu.solve(&b);
        let ax = a.mul(&x);
        let ay = a.mul(&y);
        for i in 0..3 {
            for j in 0..2 {
                assert!((ax[(i, j)] - b[(i, j)]).abs() < 1e-12);
                assert!((ay[(i, j)] - b[(i, j)]).abs() < 1e-12);
            }
        }
        assert!((cholesky_logdet(&l).exp() - lu.det()).abs() < 1e-10);
        // det by cofactor expansion: 4(6−0.04) − 1(2−0.1) + 0.5(0.2−1.5) = 21.29
        assert!((lu.det() - 21.29).abs() < 1e-10, "{}", lu.det());
    }

    /// Non-SPD and singular matrices are reported, not panicked on.
    #[test]
    fn indefinite_and_singular_matrices_are_errors() {
        let a = Mat::from_rows(&[vec![1.0, 2.0], vec![2.0, 1.0]]).unwrap();
        assert!(matches!(
            cholesky(&a, "A"),
            Err(PilcoError::NotPositiveDefinite { pivot: 1, .. })
        ));
        let s = Mat::from_rows(&[vec![1.0, 2.0], vec![2.0, 4.0]]).unwrap();
        assert!(matches!(Lu::new(&s, "S"), Err(PilcoError::Singular { .. })));
        assert!(Mat::<f64>::from_rows(&[vec![1.0], vec![1.0, 2.0]]).is_err());
    }
}
