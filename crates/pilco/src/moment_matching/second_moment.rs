//! The O(N²) heart of moment matching's covariance (thesis eqs. 2.53–2.55):
//! Σᵢⱼ wᵢⱼ exp(Eᵢⱼ) with wᵢⱼ = β_aᵢ β_bⱼ − [a = b](K_a⁻¹)ᵢⱼ and
//! Eᵢⱼ = log k_a(xᵢ, m) + log k_b(xⱼ, m) + ½ zᵢⱼᵀ R⁻¹S zᵢⱼ, zᵢⱼ = Λa⁻¹νᵢ + Λb⁻¹νⱼ
//! (the |R|^{-½} factor is applied by the caller).
//!
//! Two evaluations of the same sum:
//! * [`weighted_q_sum_generic`] evaluates every term in the caller's scalar type; needed when the
//!   training inputs, β or length-scales carry derivatives (the RBF policy, whose "training set"
//!   is its parameters).
//! * [`weighted_q_sum_constant_basis`] is for the dynamics GP, where only m and S carry
//!   derivatives. With νᵢ = ν̄ᵢ + ε (ν̄ the value, ε = −(m − m̄) the derivative part common to all
//!   i) and W̃ᵢⱼ = wᵢⱼ exp(Ēᵢⱼ), the derivative of the sum is Σᵢⱼ W̃ᵢⱼ dEᵢⱼ, and every such sum
//!   collapses to D × D weighted moments of ν̄, e.g. Σᵢⱼ W̃ᵢⱼ νᵢνⱼᵀ = Ḡ + ḡ_r εᵀ + ε ḡ_cᵀ + s εεᵀ.
//!   The N² work is then plain `f64`, and derivative lanes touch only D × D quantities — for
//!   forward-mode gradients this removes the factor of derivative lanes from the dominant cost.

use crate::linalg::{dot, Mat};
use crate::scalar::Scalar;

/// Σᵢⱼ wᵢⱼ exp(Eᵢⱼ) with every quantity in the scalar type `T`. `r_inv_s` is R⁻¹S.
#[allow(clippy::too_many_arguments)] // the sum's ingredients, each named in the module doc
pub(crate) fn weighted_q_sum_generic<T: Scalar>(
    nu: &Mat<T>,
    ila: &[T],
    ilb: &[T],
    r_inv_s: &Mat<T>,
    log_ka: &[T],
    log_kb: &[T],
    beta_a: &[T],
    beta_b: &[T],
    inv_k: Option<&Mat<f64>>,
) -> T {
    let (n, d) = (nu.rows(), nu.cols());
    let scaled = |il: &[T]| -> Vec<Vec<T>> {
        (0..n)
            .map(|i| (0..d).map(|q| nu[(i, q)] * il[q] * il[q]).collect())
            .collect()
    };
    let (za, zb) = (scaled(ila), scaled(ilb));
    let half = |z: &[T]| -> Vec<T> { r_inv_s.mul_vec(z).into_iter().map(|v| v * 0.5).collect() };
    let qa: Vec<Vec<T>> = za.iter().map(|z| half(z)).collect();
    let sa: Vec<T> = (0..n).map(|i| dot(&qa[i], &za[i]) + log_ka[i]).collect();
    let sb: Vec<T> = (0..n)
        .map(|j| dot(&half(&zb[j]), &zb[j]) + log_kb[j])
        .collect();
    let mut beta_q_beta = T::zero();
    let mut trace_inv_k_q = T::zero();
    for i in 0..n {
        let mut row = T::zero();
        for j in 0..n {
            let qij = (sa[i] + sb[j] + dot(&qa[i], &zb[j]) * 2.0).exp();
            row += qij * beta_b[j];
            if let Some(ik) = inv_k {
                trace_inv_k_q += qij * ik[(i, j)];
            }
        }
        beta_q_beta += row * beta_a[i];
    }
    beta_q_beta - trace_inv_k_q
}

/// The `f64` part of the constant-basis sum for one output pair: the exact sum s = Σ W̃ᵢⱼ and the
/// weighted moments of ν̄ its derivative is assembled from. It depends only on the values of m and
/// S, so forward-mode passes over different parameter lanes can share it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PairMoments {
    total: f64,
    /// Σᵢⱼ W̃ᵢⱼ ν̄ᵢν̄ⱼᵀ (D × D row-major).
    cross: Vec<f64>,
    /// Σᵢ rᵢ ν̄ᵢν̄ᵢᵀ with row sums rᵢ = Σⱼ W̃ᵢⱼ.
    rows: Vec<f64>,
    /// Σⱼ cⱼ ν̄ⱼν̄ⱼᵀ with column sums cⱼ = Σᵢ W̃ᵢⱼ.
    cols: Vec<f64>,
    /// Σᵢ rᵢ ν̄ᵢ.
    row_first: Vec<f64>,
    /// Σⱼ cⱼ ν̄ⱼ.
    col_first: Vec<f64>,
}

/// [`PairMoments`] for inputs with values `nu` (N × D), inverse length-scales `ila`, `ilb`, the
/// value of R⁻¹S (D × D row-major), log k(xᵢ, m) values, β rows and K⁻¹ (for a = b).
#[allow(clippy::too_many_arguments)] // the sum's ingredients, each named in the module doc
pub(crate) fn pair_moments(
    nu: &Mat<f64>,
    ila: &[f64],
    ilb: &[f64],
    r_inv_s: &[f64],
    log_ka: &[f64],
    log_kb: &[f64],
    beta_a: &[f64],
    beta_b: &[f64],
    inv_k: Option<&Mat<f64>>,
) -> PairMoments {
    let (n, d) = (nu.rows(), nu.cols());
    let ila2: Vec<f64> = ila.iter().map(|v| v * v).collect();
    let ilb2: Vec<f64> = ilb.iter().map(|v| v * v).collect();
    let times_hq = |z: &[f64]| -> Vec<f64> {
        (0..d)
            .map(|p| (0..d).map(|q| 0.5 * r_inv_s[p * d + q] * z[q]).sum())
            .collect()
    };
    let za: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..d).map(|q| nu[(i, q)] * ila2[q]).collect())
        .collect();
    let zb: Vec<Vec<f64>> = (0..n)
        .map(|j| (0..d).map(|q| nu[(j, q)] * ilb2[q]).collect())
        .collect();
    let qa: Vec<Vec<f64>> = za.iter().map(|z| times_hq(z)).collect();
    let sa: Vec<f64> = (0..n).map(|i| dot(&qa[i], &za[i]) + log_ka[i]).collect();
    let sb: Vec<f64> = (0..n)
        .map(|j| dot(&times_hq(&zb[j]), &zb[j]) + log_kb[j])
        .collect();
    // One pass over the N² weights W̃ᵢⱼ, accumulating their sum, row and column sums and W̃ν̄,
    // without storing the N × N matrix.
    let (mut total, mut row_sum, mut col_sum) = (0.0, vec![0.0; n], vec![0.0; n]);
    let mut cross = vec![0.0; d * d];
    let mut w_nu = vec![0.0; d];
    for i in 0..n {
        w_nu.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            let mut w = beta_a[i] * beta_b[j];
            if let Some(ik) = inv_k {
                w -= ik[(i, j)];
            }
            let wt = w * (sa[i] + sb[j] + 2.0 * dot(&qa[i], &zb[j])).exp();
            row_sum[i] += wt;
            col_sum[j] += wt;
            for (acc, v) in w_nu.iter_mut().zip(nu.row(j)) {
                *acc += wt * v;
            }
        }
        total += row_sum[i];
        for p in 0..d {
            for q in 0..d {
                cross[p * d + q] += nu[(i, p)] * w_nu[q];
            }
        }
    }
    let weighted = |w: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut g = vec![0.0; d * d];
        let mut v = vec![0.0; d];
        for i in 0..n {
            for p in 0..d {
                v[p] += w[i] * nu[(i, p)];
                for q in 0..d {
                    g[p * d + q] += w[i] * nu[(i, p)] * nu[(i, q)];
                }
            }
        }
        (g, v)
    };
    let (rows, row_first) = weighted(&row_sum);
    let (cols, col_first) = weighted(&col_sum);
    PairMoments {
        total,
        cross,
        rows,
        cols,
        row_first,
        col_first,
    }
}

/// The sum as a `T` with the exact value `pm.total` and the derivative carried by `eps` (the
/// derivative part of ν, value zero) and the derivative-carrying R⁻¹S.
pub(crate) fn attach_derivatives<T: Scalar>(
    pm: &PairMoments,
    eps: &[T],
    ila: &[f64],
    ilb: &[f64],
    r_inv_s: &Mat<T>,
) -> T {
    let d = eps.len();
    let ila2: Vec<f64> = ila.iter().map(|v| v * v).collect();
    let ilb2: Vec<f64> = ilb.iter().map(|v| v * v).collect();
    // Σ W̃ (ν̄ᵢ + ε)(ν̄ⱼ + ε)ᵀ = G + g₁εᵀ + εg₂ᵀ + s εεᵀ.
    let moment = |g: &[f64], g1: &[f64], g2: &[f64]| -> Vec<T> {
        let mut out = Vec::with_capacity(d * d);
        for p in 0..d {
            for q in 0..d {
                out.push(
                    eps[q] * g1[p] + eps[p] * g2[q] + eps[p] * eps[q] * pm.total + g[p * d + q],
                );
            }
        }
        out
    };
    let p_cross = moment(&pm.cross, &pm.row_first, &pm.col_first);
    let p_a = moment(&pm.rows, &pm.row_first, &pm.row_first);
    let p_b = moment(&pm.cols, &pm.col_first, &pm.col_first);
    // Σ_pq (½R⁻¹S)_pq l1_p P_pq l2_q.
    let quad = |pm: &[T], l1: &[f64], l2: &[f64]| -> T {
        let mut acc = T::zero();
        for p in 0..d {
            for q in 0..d {
                acc += r_inv_s[(p, q)] * pm[p * d + q] * (0.5 * l1[p] * l2[q]);
            }
        }
        acc
    };
    let trace_scaled = |pm: &[T], l: &[f64]| -> T {
        let mut acc = T::zero();
        for p in 0..d {
            acc += pm[p * d + p] * l[p];
        }
        acc
    };
    // d(Σ W̃ E) with E's three quadratic forms and the −½νᵀΛ⁻¹ν of log k_a, log k_b.
    let surrogate =
        quad(&p_a, &ila2, &ila2) + quad(&p_b, &ilb2, &ilb2) + quad(&p_cross, &ila2, &ilb2) * 2.0
            - (trace_scaled(&p_a, &ila2) + trace_scaled(&p_b, &ilb2)) * 0.5;
    // Keep the surrogate's derivative, replace its value by the exact sum.
    surrogate - surrogate.re() + pm.total
}
