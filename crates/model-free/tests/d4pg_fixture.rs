//! D4PG's critic and actor losses against PyTorch (`tools/make_d4pg_fixture.py`, acme's
//! `l2_project`, `categorical` and `dpg` losses): the C51 projection (shifted atoms beyond both
//! ends of the support, a terminal with discount 0), the target distribution of the target
//! networks, the cross-entropy, and the DPG loss with dq/da clipped by norm 1, with gradients,
//! within 1e-5 relative.

mod common;

use std::collections::BTreeMap;

use model_free::d4pg::{project, D4pg, D4pgParams};
use model_free::replay::Batch;
use nn::{Tape, Tensor};

fn fixture() -> BTreeMap<String, Tensor> {
    common::fixture("d4pg")
}

#[track_caller]
fn close(what: &str, ours: &[f32], theirs: &[f32]) {
    common::close(what, ours, theirs, 1e-5, 1e-7);
}

/// A learner with the fixture's sizes and weights, and the fixture.
fn learner() -> (D4pg, BTreeMap<String, Tensor>) {
    let f = fixture();
    let params = D4pgParams {
        atoms: 11,
        vmin: -10.0,
        vmax: 10.0,
        policy_hidden: vec![8, 8],
        critic_hidden: vec![8, 8],
        ..D4pgParams::default()
    };
    let mut d4pg = D4pg::new(&params, 5, 1, 0);
    common::set_weights(d4pg.store_mut(), &f);
    (d4pg, f)
}

fn batch(f: &BTreeMap<String, Tensor>) -> Batch {
    common::batch(f)
}

#[test]
fn the_projection_clips_at_both_ends_keeps_the_mass_and_matches_acme() {
    let (d4pg, f) = learner();
    let support = d4pg.support();
    assert_eq!(support.len(), 11);
    assert_eq!((support[0], support[5], support[10]), (-10.0, 0.0, 10.0));
    let m = project(
        support,
        f["proj/probs"].data(),
        f["proj/rewards"].data(),
        f["proj/discounts"].data(),
    );
    close("m", &m, f["proj/m"].data());
    for row in m.chunks_exact(11) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{row:?}");
    }
    // Row 1 lies wholly above vmax and row 2 below vmin; row 3 is a terminal at r = 0.7,
    // between the atoms 0 and 2.
    assert!((m[11 + 10] - 1.0).abs() < 1e-6 && (m[22] - 1.0).abs() < 1e-6);
    assert!((m[33 + 5] - 0.65).abs() < 1e-6 && (m[33 + 6] - 0.35).abs() < 1e-6);
}

#[test]
fn the_critic_cross_entropy_on_the_target_networks_matches_acme() {
    let (d4pg, f) = learner();
    let b = batch(&f);
    let target = d4pg.target_distribution(&b);
    close("target m", target.data(), f["target_m"].data());
    let tape = Tape::new(d4pg.store());
    let (loss, _) = d4pg.critic_loss(&tape, &b, &target);
    close("critic_loss", &[loss.item()], f["critic_loss"].data());
    let grads = tape.backward(loss).unwrap();
    let w = "critic/in/weight";
    let g = grads
        .param(d4pg.store().id(w).unwrap())
        .expect("critic gradient");
    close(w, g.data(), f[&format!("grad/critic_loss/{w}")].data());
}

#[test]
fn the_dpg_loss_with_dqda_clipped_by_norm_matches_acme() {
    let (d4pg, f) = learner();
    let tape = Tape::new(d4pg.store());
    let (loss, _, _) = d4pg.policy_loss(&tape, &f["next_obs"]).unwrap();
    close("policy_loss", &[loss.item()], f["policy_loss"].data());
    let want: f32 = f["dqda"]
        .data()
        .chunks_exact(2)
        .map(|d| 0.5 * (d[0] * d[0] + d[1] * d[1]))
        .sum::<f32>()
        / 4.0;
    assert!(
        (loss.item() - want).abs() < 1e-5,
        "{} vs {want}",
        loss.item()
    );
    let grads = tape.backward(loss).unwrap();
    let w = "actor/in/weight";
    let g = grads
        .param(d4pg.store().id(w).unwrap())
        .expect("actor gradient");
    close(w, g.data(), f[&format!("grad/policy_loss/{w}")].data());
}
