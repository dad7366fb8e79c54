//! PPO's loss, gradients and GAE against CleanRL's formulas computed by PyTorch
//! (`tools/make_ppo_fixture.py`).

mod common;

use std::collections::BTreeMap;

use model_free::ppo::{Minibatch, Ppo, PpoParams};
use nn::Tensor;

fn fixture() -> BTreeMap<String, Tensor> {
    common::fixture("ppo")
}

fn close(what: &str, ours: &[f32], theirs: &[f32], tol: f32) {
    common::close(what, ours, theirs, tol, tol);
}

#[test]
fn the_clipped_surrogate_value_clipping_and_entropy_match_pytorch() {
    let f = fixture();
    let params = PpoParams {
        hidden: vec![8],
        ent_coef: 0.01,
        ..PpoParams::default()
    };
    let mut ppo = Ppo::new(&params, 5, 1, 1000, 0);
    common::set_weights(ppo.store_mut(), &f);
    let v = |k: &str| f[k].data().to_vec();
    let mb = Minibatch {
        obs: f["obs"].clone(),
        actions: f["actions"].clone(),
        old_logp: v("old_logp"),
        adv: v("adv"),
        returns: v("returns"),
        old_values: v("old_values"),
    };
    let (m, grads) = ppo.losses(&mb).unwrap();
    for key in ["loss", "policy_loss", "value_loss", "entropy"] {
        close(key, &[m[key] as f32], &v(key), 1e-5);
    }
    // Some ratios must clip, or the surrogate's clipping would go untested.
    assert!(
        m["clipfrac"] > 0.0 && m["clipfrac"] < 1.0,
        "clipfrac {}",
        m["clipfrac"]
    );
    let store = ppo.store_mut();
    for id in store.ids() {
        let name = store.name(id).to_string();
        let g = grads.param(id).expect("every parameter has a gradient");
        close(
            &format!("∂loss/∂{name}"),
            g.data(),
            &v(&format!("grad/{name}")),
            1e-4,
        );
    }
}

#[test]
fn gae_matches_pytorch_across_a_crash() {
    let f = fixture();
    let d = |k: &str| f[k].data().to_vec();
    let (adv, ret) = Ppo::gae(
        &d("gae_rewards"),
        &d("gae_values"),
        &d("gae_dones"),
        2,
        0.9,
        0.8,
    );
    close("advantages", &adv, &d("gae_advantages"), 1e-6);
    close("returns", &ret, &d("gae_returns"), 1e-6);
}
