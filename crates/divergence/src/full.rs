//! Full-covariance versions in f64 on faer, for tests and small `d`: the Bures distance through
//! matrix square roots, the Displacement-Covariance Distance, the squared 2-Wasserstein distance,
//! KL and the squared Hellinger distance between `N(μ_p, Σ_p)` and `N(μ_q, Σ_q)`.
//!
//! Symmetric functions of a symmetric positive semi-definite matrix are computed through its
//! eigendecomposition `Σ = V Λ Vᵀ`: `f(Σ) = V f(Λ) Vᵀ`.

use faer::{Mat, MatRef, Side};

/// Why a full-covariance divergence could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FullCovError {
    /// A covariance or mean has the wrong shape.
    #[error("shapes disagree: mean of length {mean}, covariance {rows}x{cols}")]
    Shape {
        /// Length of the mean.
        mean: usize,
        /// Rows of the covariance.
        rows: usize,
        /// Columns of the covariance.
        cols: usize,
    },
    /// A covariance has a clearly negative eigenvalue.
    #[error("covariance is not positive semi-definite: eigenvalue {value}")]
    NotPsd {
        /// The most negative eigenvalue.
        value: f64,
    },
    /// A covariance must be positive definite here (KL, Hellinger) but is singular.
    #[error("covariance is singular: eigenvalue {value}")]
    Singular {
        /// The smallest eigenvalue.
        value: f64,
    },
    /// faer's symmetric eigensolver did not converge.
    #[error("eigendecomposition did not converge")]
    Eigen,
}

type Result<T> = std::result::Result<T, FullCovError>;

/// The eigenvalues (ascending) and eigenvectors of the symmetric part of `m`.
fn eigh(m: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = m.nrows();
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let e = sym
        .as_ref()
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| FullCovError::Eigen)?;
    let s = e.S().column_vector();
    Ok(((0..n).map(|i| s[i]).collect(), e.U().to_owned()))
}

/// `V f(Λ) Vᵀ`.
fn apply_fn(vals: &[f64], vecs: &Mat<f64>, f: impl Fn(f64) -> f64) -> Mat<f64> {
    let n = vals.len();
    let fv: Vec<f64> = vals.iter().map(|&v| f(v)).collect();
    Mat::from_fn(n, n, |i, j| {
        (0..n).map(|k| vecs[(i, k)] * fv[k] * vecs[(j, k)]).sum()
    })
}

fn check_psd(vals: &[f64]) -> Result<()> {
    let scale = vals.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    match vals.first() {
        Some(&v) if v < -1e-10 * scale => Err(FullCovError::NotPsd { value: v }),
        _ => Ok(()),
    }
}

fn check(mean: &[f64], cov: MatRef<'_, f64>) -> Result<()> {
    if cov.nrows() != mean.len() || cov.ncols() != mean.len() {
        return Err(FullCovError::Shape {
            mean: mean.len(),
            rows: cov.nrows(),
            cols: cov.ncols(),
        });
    }
    Ok(())
}

/// The principal square root of a symmetric PSD matrix (eigenvalues within rounding of zero are
/// clamped to 0).
///
/// # Errors
/// [`FullCovError::NotPsd`] or [`FullCovError::Eigen`].
pub fn sqrtm(m: MatRef<'_, f64>) -> Result<Mat<f64>> {
    let (vals, vecs) = eigh(m)?;
    check_psd(&vals)?;
    Ok(apply_fn(&vals, &vecs, |v| v.max(0.0).sqrt()))
}

fn trace(m: MatRef<'_, f64>) -> f64 {
    (0..m.nrows()).map(|i| m[(i, i)]).sum()
}

fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The squared Bures distance `tr Σ_p + tr Σ_q − 2 tr (Σ_p^{½} Σ_q Σ_p^{½})^{½}` (≥ 0).
///
/// # Errors
/// As [`sqrtm`], and [`FullCovError::Shape`] if the matrices differ in size.
pub fn bures_sq(sp: MatRef<'_, f64>, sq: MatRef<'_, f64>) -> Result<f64> {
    if sp.nrows() != sq.nrows() || sp.ncols() != sq.ncols() || sp.nrows() != sp.ncols() {
        return Err(FullCovError::Shape {
            mean: sp.nrows(),
            rows: sq.nrows(),
            cols: sq.ncols(),
        });
    }
    let r = sqrtm(sp)?;
    let cross = &r * sq * &r;
    let cross_root = sqrtm(cross.as_ref())?;
    Ok((trace(sp) + trace(sq) - 2.0 * trace(cross_root.as_ref())).max(0.0))
}

/// The Bures distance `B(Σ_p, Σ_q)`, the covariance term of eq. (4).
///
/// # Errors
/// As [`bures_sq`].
pub fn bures(sp: MatRef<'_, f64>, sq: MatRef<'_, f64>) -> Result<f64> {
    bures_sq(sp, sq).map(f64::sqrt)
}

/// The Displacement-Covariance Distance `‖μ_p − μ_q‖₂ + B(Σ_p, Σ_q)` (eq. 4, see
/// [`crate::gaussian::dcd`]).
///
/// # Errors
/// As [`bures_sq`], and [`FullCovError::Shape`] if a mean does not match its covariance.
pub fn dcd(mp: &[f64], sp: MatRef<'_, f64>, mq: &[f64], sq: MatRef<'_, f64>) -> Result<f64> {
    check(mp, sp)?;
    check(mq, sq)?;
    Ok(sq_dist(mp, mq).sqrt() + bures(sp, sq)?)
}

/// The squared 2-Wasserstein distance `‖μ_p − μ_q‖₂² + B(Σ_p, Σ_q)²`.
///
/// # Errors
/// As [`dcd`].
pub fn w2_sq(mp: &[f64], sp: MatRef<'_, f64>, mq: &[f64], sq: MatRef<'_, f64>) -> Result<f64> {
    check(mp, sp)?;
    check(mq, sq)?;
    Ok(sq_dist(mp, mq) + bures_sq(sp, sq)?)
}

/// `(Σ⁻¹, ln det Σ)` of a positive definite matrix.
fn inv_logdet(m: MatRef<'_, f64>) -> Result<(Mat<f64>, f64)> {
    let (vals, vecs) = eigh(m)?;
    let scale = vals.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    if vals[0] <= 1e-14 * scale {
        return Err(FullCovError::Singular { value: vals[0] });
    }
    Ok((
        apply_fn(&vals, &vecs, |v| 1.0 / v),
        vals.iter().map(|v| v.ln()).sum(),
    ))
}

fn quad(m: &Mat<f64>, v: &[f64]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| (0..n).map(|j| v[i] * m[(i, j)] * v[j]).sum::<f64>())
        .sum()
}

/// `KL(q ‖ p) = ½ [tr(Σ_p⁻¹ Σ_q) + (μ_p − μ_q)ᵀ Σ_p⁻¹ (μ_p − μ_q) − d + ln det Σ_p − ln det Σ_q]`.
///
/// # Errors
/// [`FullCovError::Singular`] if a covariance is singular, and as [`dcd`].
pub fn kl(mq: &[f64], sq: MatRef<'_, f64>, mp: &[f64], sp: MatRef<'_, f64>) -> Result<f64> {
    check(mp, sp)?;
    check(mq, sq)?;
    let (pinv, ldp) = inv_logdet(sp)?;
    let (_, ldq) = inv_logdet(sq)?;
    let tr = trace((&pinv * sq).as_ref());
    let dm: Vec<f64> = mp.iter().zip(mq).map(|(a, b)| a - b).collect();
    Ok(0.5 * (tr + quad(&pinv, &dm) - mp.len() as f64 + ldp - ldq))
}

/// The squared Hellinger distance
/// `1 − det(Σ_p)^¼ det(Σ_q)^¼ / det(Σ̄)^½ · exp(−⅛ Δμᵀ Σ̄⁻¹ Δμ)` with `Σ̄ = (Σ_p + Σ_q)/2`.
///
/// # Errors
/// As [`kl`].
pub fn hellinger_sq(
    mp: &[f64],
    sp: MatRef<'_, f64>,
    mq: &[f64],
    sq: MatRef<'_, f64>,
) -> Result<f64> {
    check(mp, sp)?;
    check(mq, sq)?;
    let n = mp.len();
    let avg = Mat::from_fn(n, n, |i, j| 0.5 * (sp[(i, j)] + sq[(i, j)]));
    let (ainv, lda) = inv_logdet(avg.as_ref())?;
    let (_, ldp) = inv_logdet(sp)?;
    let (_, ldq) = inv_logdet(sq)?;
    let dm: Vec<f64> = mp.iter().zip(mq).map(|(a, b)| a - b).collect();
    let ln_bc = 0.25 * (ldp + ldq) - 0.5 * lda - 0.125 * quad(&ainv, &dm);
    Ok(-ln_bc.exp_m1())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(v: &[f64]) -> Mat<f64> {
        Mat::from_fn(v.len(), v.len(), |i, j| if i == j { v[i] } else { 0.0 })
    }

    #[test]
    fn sqrtm_squares_back() {
        let a = Mat::from_fn(3, 3, |i, j| {
            [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]][i][j]
        });
        let r = sqrtm(a.as_ref()).unwrap();
        let back = &r * &r;
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[(i, j)] - a[(i, j)]).abs() < 1e-12);
            }
        }
        let neg = diag(&[1.0, -1.0]);
        assert!(matches!(
            sqrtm(neg.as_ref()),
            Err(FullCovError::NotPsd { .. })
        ));
    }

    #[test]
    fn bures_of_commuting_matrices_is_the_root_difference() {
        let (p, q) = (diag(&[4.0, 1.0, 9.0]), diag(&[1.0, 1.0, 16.0]));
        // ‖(2,1,3) − (1,1,4)‖ = √2
        assert!((bures(p.as_ref(), q.as_ref()).unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!(bures(p.as_ref(), p.as_ref()).unwrap() < 1e-7);
        assert!(matches!(
            dcd(&[0.0; 2], p.as_ref(), &[0.0; 3], q.as_ref()),
            Err(FullCovError::Shape { .. })
        ));
    }
}
