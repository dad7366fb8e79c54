//! The RSSM against DreamerV1's structure: parameter counts, observe/obs_step agreement, fused and
//! composed cells, every divergence, imagination and config strings.

mod common;

use divergence::DivergenceKind;
use ls3c::CellKind;
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;
use rssm::{param_table, Rssm, RssmConfig};

fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

fn small(cell: CellKind) -> RssmConfig {
    RssmConfig {
        stoch: 3,
        deter: 5,
        hidden: 4,
        action: 2,
        embed: 6,
        cell,
        ..RssmConfig::default()
    }
}

#[test]
fn parameter_counts_reproduce_the_paper() {
    let gru = param_table(&RssmConfig::default());
    let want = [
        ("img1", 6_600),
        ("cell", 241_200),
        ("img2", 40_200),
        ("img3", 12_060),
        ("obs1", 256_200),
        ("obs2", 12_060),
    ];
    assert_eq!(gru, want);
    assert_eq!(gru.iter().map(|(_, n)| n).sum::<usize>(), 568_320);
    let ls3c = param_table(&RssmConfig {
        cell: CellKind::Ls3c,
        ..RssmConfig::default()
    });
    assert_eq!(ls3c[1], ("cell", 160_400));
    assert_eq!(ls3c.iter().map(|(_, n)| n).sum::<usize>(), 487_520);
    // 568,320 − 487,520 = 80,800, the paper's "about 14.2%".
    // Image embeddings (E = 1024) give docs/reference/algorithms.md's 557,120.
    let img = param_table(&RssmConfig {
        embed: 1024,
        ..RssmConfig::default()
    });
    assert_eq!(img.iter().map(|(_, n)| n).sum::<usize>(), 557_120);
}

fn data(t: usize, b: usize, c: &RssmConfig) -> (Tensor, Tensor) {
    (
        nn::gradcheck::rand_tensor(&[t, b, c.embed], -1.0, 1.0, 1),
        nn::gradcheck::rand_tensor(&[t, b, c.action], -1.0, 1.0, 2),
    )
}

#[test]
fn observe_matches_repeated_obs_step() {
    for cell in [CellKind::Gru, CellKind::Ls3c] {
        let c = small(cell);
        let mut store = ParamStore::new();
        let m = Rssm::new(&c, &mut store, "rssm", &mut rng(0));
        let (e, a) = data(4, 3, &c);
        let tape = Tape::new(&store);
        let obs = m.observe(
            tape.constant(e.clone()),
            tape.constant(a.clone()),
            None,
            &mut rng(9),
        );
        let steps = common::obs_steps(&m, &tape, &e, &a, &mut rng(9));
        for (t, (post, prior)) in steps.iter().enumerate() {
            for (x, y) in [
                (post.stoch, obs.post[t].stoch),
                (prior.stoch, obs.prior[t].stoch),
                (post.deter, obs.post[t].deter),
            ] {
                assert!(x.value().max_abs_diff(&y.value()) < 1e-5, "{cell} step {t}");
            }
        }
        let f = obs.features();
        assert_eq!(f.dims(), vec![12, c.stoch + c.deter]);
        for s in obs.post.iter().chain(&obs.prior) {
            assert!(s
                .dist
                .gaussian()
                .expect("gaussian latents")
                .std
                .value()
                .data()
                .iter()
                .all(|v| *v >= 0.1));
        }
    }
}

/// Divergence loss and gradients of every parameter, with the fused or the composed cell.
fn loss_and_grads(c: &RssmConfig) -> (f32, Vec<Tensor>) {
    let mut store = ParamStore::new();
    let m = Rssm::new(c, &mut store, "rssm", &mut rng(0));
    let (e, a) = data(5, 2, c);
    let tape = Tape::new(&store);
    tape.set_nan_check(true);
    let obs = m.observe(tape.constant(e), tape.constant(a), None, &mut rng(3));
    let l = m.divergence_loss(&obs);
    let loss = l.loss + obs.features().square().mean();
    let lv = loss.item();
    let g = tape.backward(loss).expect("finite gradients");
    let grads = store
        .ids()
        .iter()
        .map(|&id| {
            g.param(id)
                .expect("every parameter gets a gradient")
                .clone()
        })
        .collect();
    (lv, grads)
}

#[test]
fn fused_and_composed_cells_agree_through_a_sequence() {
    for cell in [CellKind::Gru, CellKind::Ls3c] {
        let c = RssmConfig {
            free_nats: Some(0.0),
            ..small(cell)
        };
        let (lf, gf) = loss_and_grads(&c);
        let (lc, gc) = loss_and_grads(&RssmConfig { fused: false, ..c });
        assert!((lf - lc).abs() < 1e-5, "{cell}: {lf} vs {lc}");
        for (i, (x, y)) in gf.iter().zip(&gc).enumerate() {
            assert!(
                x.max_abs_diff(y) < 1e-4,
                "{cell} param {i}: {}",
                x.max_abs_diff(y)
            );
        }
    }
}

#[test]
fn every_divergence_trains_every_parameter() {
    for div in [
        DivergenceKind::Kl,
        DivergenceKind::Hellinger,
        DivergenceKind::Dcd,
        DivergenceKind::W2Squared,
    ] {
        for cell in [CellKind::Gru, CellKind::Ls3c] {
            let c = RssmConfig {
                divergence: div,
                free_nats: Some(0.0),
                ..small(cell)
            };
            let (l, g) = loss_and_grads(&c);
            assert!(
                l.is_finite() && g.iter().all(|t| t.all_finite()),
                "{div} {cell}"
            );
        }
    }
}

#[test]
fn imagine_follows_the_policy() {
    let c = small(CellKind::Ls3c);
    let mut store = ParamStore::new();
    let m = Rssm::new(&c, &mut store, "rssm", &mut rng(0));
    let (e, a) = data(3, 2, &c);
    let tape = Tape::new(&store);
    let obs = m.observe(tape.constant(e), tape.constant(a), None, &mut rng(1));
    let start = obs.flatten();
    assert_eq!(start.deter.dims(), vec![6, c.deter]);
    let gain = tape.leaf(Tensor::full([c.action], 0.5));
    let mut calls = Vec::new();
    let traj = m.imagine(
        &start,
        4,
        |k, s| {
            calls.push(k);
            // A differentiable toy policy on the detached feature.
            s.feature().detach().slice_last(0, c.action).tanh() * gain
        },
        &mut rng(2),
    );
    assert_eq!(calls, vec![0, 1, 2, 3]);
    assert_eq!(traj.len(), 4);
    assert_eq!(traj[3].feature().dims(), vec![6, c.stoch + c.deter]);
    let g = tape.backward(traj[3].feature().sum()).unwrap();
    assert!(
        g.wrt(gain).unwrap().data().iter().any(|v| *v != 0.0),
        "actions are reparameterised into the dynamics"
    );
}

#[test]
fn config_strings_pick_cell_and_divergence() {
    let c: RssmConfig = serde_json::from_str(r#"{"cell": "ls3c", "divergence": "dcd"}"#).unwrap();
    assert_eq!(
        (c.cell, c.divergence, c.deter),
        (CellKind::Ls3c, DivergenceKind::Dcd, 200)
    );
    assert_eq!(c.divergence_config().free_nats(), 0.0);
    let c: RssmConfig = serde_json::from_str(
        r#"{"ls3c_transition": {"shift_diagonal": {"reach": 1}}, "cell": "ls3c"}"#,
    )
    .unwrap();
    assert_eq!(param_table(&c)[1].1, 161_000);
    assert!(serde_json::from_str::<RssmConfig>(r#"{"cell": "lstm"}"#).is_err());
    assert!(serde_json::from_str::<RssmConfig>(r#"{"divergence": "js"}"#).is_err());
    assert!(serde_json::from_str::<RssmConfig>(r#"{"celll": "gru"}"#).is_err());
}

#[test]
fn adam_reduces_every_divergence_with_ls3c() {
    use nn::optim::{Adam, AdamConfig};
    for div in [
        DivergenceKind::Kl,
        DivergenceKind::Hellinger,
        DivergenceKind::Dcd,
    ] {
        let c = RssmConfig {
            divergence: div,
            free_nats: Some(0.0),
            ..small(CellKind::Ls3c)
        };
        let mut store = ParamStore::new();
        let m = Rssm::new(&c, &mut store, "rssm", &mut rng(0));
        let mut opt = Adam::new(
            store.ids(),
            AdamConfig {
                lr: 1e-2,
                ..AdamConfig::default()
            },
        );
        let (e, a) = data(6, 4, &c);
        let mut losses = Vec::new();
        for step in 0..40 {
            let grads = {
                let tape = Tape::new(&store);
                let obs = m.observe(
                    tape.constant(e.clone()),
                    tape.constant(a.clone()),
                    None,
                    &mut rng(step),
                );
                let l = m.divergence_loss(&obs).loss;
                losses.push(l.item());
                tape.backward(l).unwrap()
            };
            opt.step(&mut store, &grads);
        }
        let (first, last) = (losses[0], losses[losses.len() - 1]);
        assert!(last < 0.7 * first, "{div}: {first} -> {last}");
    }
}
