//! Divergences between diagonal Gaussians `N(μ, diag σ²)` over the last axis, each returning one
//! value per row (`[.., d]` → `[..]`), differentiable in all four arguments.
//!
//! | function | formula | metric? |
//! |---|---|---|
//! | [`kl`] | `KL(q‖p) = Σ ln(σ_p/σ_q) + (σ_q² + (μ_q − μ_p)²)/(2σ_p²) − ½` | no (asymmetric) |
//! | [`hellinger_sq`] | `H² = 1 − Π √(2σ_pσ_q/(σ_p²+σ_q²)) · exp(−¼ Σ (μ_p−μ_q)²/(σ_p²+σ_q²))` | no |
//! | [`hellinger`] | `H = √H²` | yes, `≤ 1` |
//! | [`dcd`] | `‖μ_p − μ_q‖₂ + ‖σ_p − σ_q‖₂` (eq. 4, see below) | yes |
//! | [`w2_sq`] | `‖μ_p − μ_q‖₂² + ‖σ_p − σ_q‖₂²`, the squared 2-Wasserstein distance | no (its root is) |

use nn::dist::Normal;
use nn::Var;

use crate::ops::{norm2, one_minus_exp, safe_sqrt};

fn last_sum(x: Var<'_>) -> Var<'_> {
    x.sum_axis(x.shape().rank() - 1)
}

/// `KL(q ‖ p)`, DreamerV1's divergence (note the order: posterior first).
///
/// Derivatives: `∂/∂μ_q = (μ_q − μ_p)/σ_p²`, `∂/∂σ_q = σ_q/σ_p² − 1/σ_q`,
/// `∂/∂σ_p = 1/σ_p − (σ_q² + (μ_q − μ_p)²)/σ_p³`; they grow without bound as `σ_p → 0`.
pub fn kl<'t>(q: &Normal<'t>, p: &Normal<'t>) -> Var<'t> {
    q.kl(p)
}

/// The squared Hellinger distance `H²(p, q) = 1 − BC(p, q)`, with the Bhattacharyya coefficient of
/// two Gaussians `ln BC = Σ_d [½ ln(2σ_pσ_q/(σ_p²+σ_q²)) − ¼ (μ_p−μ_q)²/(σ_p²+σ_q²)]`.
///
/// `H² = 1 − e^{ln BC}` is computed as `−expm1(ln BC)`, exact near `p = q`.
///
/// Derivative: `∂H²/∂θ = −BC · ∂ln BC/∂θ`, by the chain rule through the composed ops.
pub fn hellinger_sq<'t>(p: &Normal<'t>, q: &Normal<'t>) -> Var<'t> {
    let v = p.std.square() + q.std.square();
    let ln_ratio = ((p.std * q.std * 2.0) / v).log() * 0.5;
    let shift = (p.mean - q.mean).square() / v * 0.25;
    let ln_bc = last_sum(ln_ratio - shift);
    one_minus_exp(ln_bc)
}

/// The Hellinger distance `H = √H²` ∈ `[0, 1]`, the "Hellinger Distance" of the paper's
/// Section 4.3. The gradient at `p = q` is taken as 0.
pub fn hellinger<'t>(p: &Normal<'t>, q: &Normal<'t>) -> Var<'t> {
    safe_sqrt(hellinger_sq(p, q))
}

/// The Displacement-Covariance Distance (paper eq. 4) between diagonal Gaussians:
/// `DCD(p, q) = ‖μ_p − μ_q‖₂ + B(Σ_p, Σ_q)`.
///
/// - *displacement* (eq. 4's first term, "the Wasserstein-1 distance between the means"): the
///   optimal-transport cost `inf_γ ∫‖x − y‖ dγ` between the point masses at the means,
///   `‖μ_p − μ_q‖₂`;
/// - *covariance* (eq. 4's second term, "the difference between the covariance matrices", which
///   the paper says "simplifies to the Bures distance"): the Bures distance
///   `B(Σ_p, Σ_q) = [tr Σ_p + tr Σ_q − 2 tr (Σ_p^{½} Σ_q Σ_p^{½})^{½}]^{½}`, which for diagonal
///   covariances is `‖σ_p − σ_q‖₂`.
///
/// A sum of a metric on means and a metric on covariances, so symmetric, zero iff `p = q`, and
/// satisfying the triangle inequality (the paper's Section 3.3 claims). Finite for any `σ ≥ 0`.
///
/// Derivatives: `∂/∂μ_p = (μ_p − μ_q)/‖μ_p − μ_q‖`, `∂/∂σ_p = (σ_p − σ_q)/‖σ_p − σ_q‖` (unit
/// vectors, so bounded by 1 whatever the distributions), 0 where a norm is 0.
pub fn dcd<'t>(p: &Normal<'t>, q: &Normal<'t>) -> Var<'t> {
    norm2(p.mean - q.mean) + norm2(p.std - q.std)
}

/// The squared 2-Wasserstein distance between Gaussians, `‖μ_p − μ_q‖₂² + B(Σ_p, Σ_q)²`, with the
/// diagonal Bures term `‖σ_p − σ_q‖₂²`: the smooth variant of [`dcd`].
///
/// Derivatives: `∂/∂μ_p = 2(μ_p − μ_q)`, `∂/∂σ_p = 2(σ_p − σ_q)`.
pub fn w2_sq<'t>(p: &Normal<'t>, q: &Normal<'t>) -> Var<'t> {
    last_sum((p.mean - q.mean).square() + (p.std - q.std).square())
}

#[cfg(test)]
#[path = "gaussian_tests.rs"]
mod tests;
