//! SAC's loss terms against PyTorch (`tools/make_sac_fixture.py`, CleanRL's
//! `sac_continuous_action.py` with the stable tanh correction): for fixed weights, batch and
//! noise, the soft target y, the critics', actor's and temperature's losses and some of their
//! gradients agree within 1e-5 relative.

mod common;

use std::collections::BTreeMap;

use model_free::replay::Batch;
use model_free::sac::{Sac, SacParams};
use nn::{Tape, Tensor};

fn fixture() -> BTreeMap<String, Tensor> {
    common::fixture("sac")
}

#[track_caller]
fn close(what: &str, ours: &[f32], theirs: &[f32]) {
    common::close(what, ours, theirs, 1e-5, 1e-7);
}

/// A learner with the fixture's sizes and weights, and the fixture.
fn learner() -> (Sac, BTreeMap<String, Tensor>) {
    let f = fixture();
    let params = SacParams {
        hidden: vec![8],
        target_entropy: -2.0,
        ..SacParams::default()
    };
    let mut sac = Sac::new(&params, 5, 1, 0);
    common::set_weights(sac.store_mut(), &f);
    (sac, f)
}

fn batch(f: &BTreeMap<String, Tensor>) -> Batch {
    common::batch(f)
}

#[test]
fn the_soft_target_matches_pytorch_including_a_crash() {
    let (sac, f) = learner();
    let b = batch(&f);
    let (_, logp) = sac.sample_actions(&b.next_obs, &f["eps_next"]);
    close("next log π", logp.data(), f["next_logp"].data());
    let y = sac.soft_target(&b, &f["eps_next"]);
    close("y", y.data(), f["y"].data());
    // The crashed transition's target is its reward alone.
    assert_eq!(y.data()[1], f["rewards"].data()[1]);
}

#[test]
fn the_critic_actor_and_temperature_losses_and_gradients_match_pytorch() {
    let (sac, f) = learner();
    let b = batch(&f);
    let store = sac.store();
    let id = |name: &str| store.id(name).expect(name);
    let y = sac.soft_target(&b, &f["eps_next"]);
    let tape = Tape::new(store);
    let (q_loss, _) = sac.critic_loss(&tape, &b, &y);
    close("q_loss", &[q_loss.item()], f["q_loss"].data());
    let grads = tape.backward(q_loss).unwrap();
    let w = "critic/1/0/weight";
    let g = grads.param(id(w)).expect("critic gradient");
    close(w, g.data(), f[&format!("grad/q_loss/{w}")].data());

    let tape = Tape::new(store);
    let (actor_loss, logp) = sac.actor_loss(&tape, &b.obs, &f["eps_actor"]);
    close("actor log π", logp.value().data(), f["actor_logp"].data());
    close("actor_loss", &[actor_loss.item()], f["actor_loss"].data());
    let grads = tape.backward(actor_loss).unwrap();
    let w = "actor/0/weight";
    let g = grads.param(id(w)).expect("actor gradient");
    close(w, g.data(), f[&format!("grad/actor_loss/{w}")].data());

    let (_, logp) = sac.sample_actions(&b.obs, &f["eps_alpha"]);
    let tape = Tape::new(store);
    let alpha_loss = sac.alpha_loss(&tape, &logp);
    close("alpha_loss", &[alpha_loss.item()], f["alpha_loss"].data());
    let grads = tape.backward(alpha_loss).unwrap();
    let g = grads.param(id("log_alpha")).expect("log α gradient");
    close("log_alpha", g.data(), f["grad/alpha_loss/log_alpha"].data());
}
