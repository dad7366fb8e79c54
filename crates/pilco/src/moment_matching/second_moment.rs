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

/// The same sum when inputs, β and length-scales are constants: `nu` holds the values ν̄ᵢ, `eps`
/// the derivative part ε of ν (value zero), `log_ka`/`log_kb` the values of log k(xᵢ, m).
#[allow(clippy::too_many_arguments)] // the sum's ingredients, each named in the module doc
pub(crate) fn weighted_q_sum_constant_basis<T: Scalar>(
    nu: &Mat<f64>,
    eps: &[T],
    ila: &[f64],
    ilb: &[f64],
    r_inv_s: &Mat<T>,
    log_ka: &[f64],
    log_kb: &[f64],
    beta_a: &[f64],
    beta_b: &[f64],
    inv_k: Option<&Mat<f64>>,
) -> T {
    let (n, d) = (nu.rows(), nu.cols());
    let ila2: Vec<f64> = ila.iter().map(|v| v * v).collect();
    let ilb2: Vec<f64> = ilb.iter().map(|v| v * v).collect();
    // ½R⁻¹S at the value point.
    let mut hq = vec![0.0; d * d];
    for p in 0..d {
        for q in 0..d {
            hq[p * d + q] = 0.5 * r_inv_s[(p, q)].re();
        }
    }
    let times_hq = |z: &[f64]| -> Vec<f64> {
        (0..d)
            .map(|p| (0..d).map(|q| hq[p * d + q] * z[q]).sum())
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
    let mut g_cross = vec![0.0; d * d];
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
                g_cross[p * d + q] += nu[(i, p)] * w_nu[q];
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
    let (g_rows, g_r) = weighted(&row_sum);
    let (g_cols, g_c) = weighted(&col_sum);
    // Σ W̃ (ν̄ᵢ + ε)(ν̄ⱼ + ε)ᵀ = G + g₁εᵀ + εg₂ᵀ + s εεᵀ.
    let moment = |g: &[f64], g1: &[f64], g2: &[f64]| -> Vec<T> {
        let mut out = Vec::with_capacity(d * d);
        for p in 0..d {
            for q in 0..d {
                out.push(eps[q] * g1[p] + eps[p] * g2[q] + eps[p] * eps[q] * total + g[p * d + q]);
            }
        }
        out
    };
    let p_cross = moment(&g_cross, &g_r, &g_c);
    let p_a = moment(&g_rows, &g_r, &g_r);
    let p_b = moment(&g_cols, &g_c, &g_c);
    // Σ_pq (½R⁻¹S)_pq l1_p P_pq l2_q with the derivative-carrying R⁻¹S.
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
    surrogate - surrogate.re() + total
}
