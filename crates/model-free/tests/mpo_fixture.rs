//! MPO's E-step and M-step against PyTorch: `tools/make_mpo_fixture.py` computes acme's losses
//! (`acme/tf/losses/mpo.py`: softmax weights and the temperature dual, the action penalisation,
//! the decoupled per-dimension M-step with its multipliers) in float64 on fixed inputs, with their
//! gradients; `model_free::mpo`'s pure functions must match them to ~1e-5 relative.

mod common;

use std::collections::BTreeMap;

use model_free::mpo::{dual, e_step, m_step, nonparametric_kl, penalty_cost};
use nn::dist::Normal;
use nn::Tensor;

fn fixture() -> BTreeMap<String, Tensor> {
    common::fixture("mpo")
}

/// `got` equals `want` within 1e-5 relative (1e-6 absolute near zero), element by element.
#[track_caller]
fn close(name: &str, got: &[f32], want: &Tensor) {
    common::close(name, got, want.data(), 1e-5, 1e-6);
}

#[test]
fn e_step_weights_and_temperature_dual_match_torch() {
    let f = fixture();
    let eps = f["epsilons"].data().to_vec();
    for (q, theta, epsilon, weights, loss, grad) in [
        (
            f["q"].clone(),
            "log_temperature",
            eps[0],
            "weights",
            "temperature_loss",
            "grad_log_temperature",
        ),
        (
            penalty_cost(&f["actions"]),
            "log_penalty_temperature",
            eps[3],
            "penalty_weights",
            "penalty_temperature_loss",
            "grad_log_penalty_temperature",
        ),
    ] {
        if theta == "log_penalty_temperature" {
            close("penalty_cost", q.data(), &f["penalty_cost"]);
        }
        let tape = nn::tape();
        let theta_leaf = tape.leaf(f[theta].clone());
        let (w, l) = e_step(&q, dual(theta_leaf), epsilon);
        close(weights, w.data(), &f[weights]);
        close(loss, &[l.item()], &f[loss]);
        let grads = tape.backward(l).unwrap();
        close(grad, grads.wrt(theta_leaf).unwrap().data(), &f[grad]);
    }
}

#[test]
fn decoupled_m_step_losses_kls_and_gradients_match_torch() {
    let f = fixture();
    let eps = f["epsilons"].data().to_vec();
    let tape = nn::tape();
    let (w_q, _) = e_step(
        &f["q"],
        dual(tape.constant(f["log_temperature"].clone())),
        eps[0],
    );
    let cost = penalty_cost(&f["actions"]);
    let (w_c, _) = e_step(
        &cost,
        dual(tape.constant(f["log_penalty_temperature"].clone())),
        eps[3],
    );
    let weights = w_q.zip_map(&w_c, |a, b| a + b);
    let leaf = |k: &str| tape.leaf(f[k].clone());
    let (mean, std) = (leaf("online_mean"), leaf("online_std"));
    let (log_alpha_mean, log_alpha_std) = (leaf("log_alpha_mean"), leaf("log_alpha_std"));
    let c = |k: &str| tape.constant(f[k].clone());
    let m = m_step(
        Normal::new(mean, std),
        Normal::new(c("target_mean"), c("target_std")),
        c("actions"),
        &weights,
        (dual(log_alpha_mean), dual(log_alpha_std)),
        (eps[1], eps[2]),
    );
    close(
        "cross_entropy",
        &[m.cross_entropy.item()],
        &f["cross_entropy"],
    );
    close("kl_mean", m.kl_mean.data(), &f["kl_mean"]);
    close("kl_std", m.kl_std.data(), &f["kl_std"]);
    close("kl_penalty", &[m.kl_penalty.item()], &f["kl_penalty"]);
    close("alpha_loss", &[m.alpha_loss.item()], &f["alpha_loss"]);
    close("m_loss", &[m.loss.item()], &f["m_loss"]);
    let grads = tape.backward(m.loss).unwrap();
    for (v, k) in [
        (mean, "grad_online_mean"),
        (std, "grad_online_std"),
        (log_alpha_mean, "grad_log_alpha_mean"),
        (log_alpha_std, "grad_log_alpha_std"),
    ] {
        close(k, grads.wrt(v).unwrap().data(), &f[k]);
    }
}

#[test]
fn the_nonparametric_kl_is_zero_for_uniform_weights_and_ln_n_for_one_hot() {
    let uniform = Tensor::full([2, 4], 0.25);
    assert!(nonparametric_kl(&uniform).abs() < 1e-6);
    let one_hot = Tensor::from_vec(vec![1.0, 0.0, 0.0, 0.0], [1, 4]);
    assert!((nonparametric_kl(&one_hot) - 4f32.ln()).abs() < 1e-5);
}
