//! Divergences between products of categoricals given by logits `[.., S, K]` (S variables of K
//! classes, the latents of DreamerV2/V3), one value per row (`[.., S, K]` → `[..]`).
//!
//! The Displacement-Covariance Distance needs a ground metric between classes, which categorical
//! latents do not have, so it is defined for Gaussians only.

use nn::Var;

use crate::ops::one_minus_exp;

fn last_sum(x: Var<'_>) -> Var<'_> {
    x.sum_axis(x.shape().rank() - 1)
}

/// `KL(q ‖ p) = Σ_s Σ_k q_sk (ln q_sk − ln p_sk)`, summed over the S variables.
///
/// Derivative (through the composed ops): `∂/∂ℓ^q_k = q_k (ln q_k − ln p_k − KL_s)`,
/// `∂/∂ℓ^p_k = p_k − q_k`, per variable.
pub fn kl<'t>(q_logits: Var<'t>, p_logits: Var<'t>) -> Var<'t> {
    let (lq, lp) = (q_logits.log_softmax(), p_logits.log_softmax());
    last_sum(last_sum(lq.exp() * (lq - lp)))
}

/// `H² = 1 − Π_s Σ_k √(p_sk q_sk)`: the squared Hellinger distance of the product distributions.
/// `ln Σ_k √(p q) = logsumexp_k(½(ln p + ln q))` is computed as `v − log_softmax(v)` at class 0.
pub fn hellinger_sq<'t>(p_logits: Var<'t>, q_logits: Var<'t>) -> Var<'t> {
    let v = (p_logits.log_softmax() + q_logits.log_softmax()) * 0.5;
    let lse = (v - v.log_softmax()).slice_last(0, 1);
    let ln_bc = last_sum(last_sum(lse));
    one_minus_exp(ln_bc)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::gradcheck::{assert_grads, rand_tensor};
    use nn::tape;

    fn probs(l: &[f32]) -> Vec<f64> {
        let m = l.iter().fold(f32::NEG_INFINITY, |a, b| a.max(*b));
        let e: Vec<f64> = l.iter().map(|v| ((v - m) as f64).exp()).collect();
        let s: f64 = e.iter().sum();
        e.iter().map(|v| v / s).collect()
    }

    #[test]
    fn match_direct_sums() {
        let (s, k) = (3, 4);
        let lq = rand_tensor(&[2, s, k], -2.0, 2.0, 1);
        let lp = rand_tensor(&[2, s, k], -2.0, 2.0, 2);
        let t = tape();
        let (vq, vp) = (t.constant(lq.clone()), t.constant(lp.clone()));
        let (klv, h2) = (kl(vq, vp).value(), hellinger_sq(vp, vq).value());
        for r in 0..2 {
            let (mut want_kl, mut bc) = (0.0, 1.0);
            for v in 0..s {
                let o = (r * s + v) * k;
                let q = probs(&lq.data()[o..o + k]);
                let p = probs(&lp.data()[o..o + k]);
                want_kl += (0..k).map(|i| q[i] * (q[i] / p[i]).ln()).sum::<f64>();
                bc *= (0..k).map(|i| (p[i] * q[i]).sqrt()).sum::<f64>();
            }
            assert!((klv.data()[r] as f64 - want_kl).abs() < 1e-5);
            assert!((h2.data()[r] as f64 - (1.0 - bc)).abs() < 1e-5);
        }
        assert!(kl(vq, vq).value().data().iter().all(|v| v.abs() < 1e-6));
        assert!(hellinger_sq(vq, vq)
            .value()
            .data()
            .iter()
            .all(|v| v.abs() < 1e-6));
    }

    #[test]
    fn gradients_match_finite_differences() {
        let lq = rand_tensor(&[2, 3, 4], -1.0, 1.0, 3);
        let lp = rand_tensor(&[2, 3, 4], -1.0, 1.0, 4);
        assert_grads(&[lq.clone(), lp.clone()], |v| kl(v[0], v[1]));
        assert_grads(&[lq, lp], |v| hellinger_sq(v[0], v[1]));
    }
}
