//! DreamerV2/V3's categorical latents: the paper's DreamerV2 parameter count, straight-through
//! one-hot samples, unimix, KL balancing and per-step free bits on categoricals, and the checks
//! that refuse what is not defined.

mod common;

use divergence::DivergenceKind;
use ls3c::CellKind;
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;
use rssm::{param_table, LatentKind, Rssm, RssmConfig};

fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

/// DreamerV2's RSSM at the sizes the paper's count implies (`docs/reference/algorithms.md`
/// §1.4: hidden = deter = 600, 32 × 32 classes, the 1080-ray embed, 2 actions).
fn dreamerv2() -> RssmConfig {
    RssmConfig {
        latent: LatentKind::Categorical,
        stoch: 32,
        classes: 32,
        deter: 600,
        hidden: 600,
        kl_balance: Some(0.8),
        free_nats: Some(0.0),
        ..RssmConfig::default()
    }
}

fn small(unimix: f32) -> RssmConfig {
    RssmConfig {
        latent: LatentKind::Categorical,
        stoch: 3,
        classes: 4,
        deter: 5,
        hidden: 4,
        embed: 6,
        unimix,
        free_nats: Some(0.0),
        ..RssmConfig::default()
    }
}

#[test]
fn dreamerv2_rssm_counts_the_papers_5_379_848_parameters() {
    let table = param_table(&dreamerv2());
    let want = [
        ("img1", 616_200),
        ("cell", 2_163_600),
        ("img2", 360_600),
        ("img3", 615_424),
        ("obs1", 1_008_600),
        ("obs2", 615_424),
    ];
    assert_eq!(table, want);
    assert_eq!(table.iter().map(|(_, n)| n).sum::<usize>(), 5_379_848);
    assert_eq!(dreamerv2().feature_dim(), 1024 + 600);
}

fn observe_small(
    c: &RssmConfig,
    store: &mut ParamStore,
) -> (Rssm, Tensor, Tensor, rand_chacha::ChaCha8Rng) {
    let m = Rssm::new(c, store, "rssm", &mut rng(0));
    let e = nn::gradcheck::rand_tensor(&[4, 3, c.embed], -1.0, 1.0, 1);
    let a = nn::gradcheck::rand_tensor(&[4, 3, c.action], -1.0, 1.0, 2);
    (m, e, a, rng(7))
}

#[test]
fn samples_are_one_hot_per_variable_and_observe_matches_obs_step() {
    let c = small(0.0);
    let mut store = ParamStore::new();
    let (m, e, a, mut r) = observe_small(&c, &mut store);
    let tape = Tape::new(&store);
    let obs = m.observe(
        tape.constant(e.clone()),
        tape.constant(a.clone()),
        None,
        &mut r,
    );
    let steps = common::obs_steps(&m, &tape, &e, &a, &mut rng(7));
    for (t, (post, prior)) in steps.iter().enumerate() {
        assert_eq!(post.stoch.value().data(), obs.post[t].stoch.value().data());
        assert_eq!(
            prior.stoch.value().data(),
            obs.prior[t].stoch.value().data()
        );
    }
    for s in obs.post.iter().chain(&obs.prior) {
        let v = s.stoch.value();
        assert_eq!(v.dims(), &[3, 12]);
        for var in v.data().chunks_exact(4) {
            assert_eq!(var.iter().filter(|x| **x == 1.0).count(), 1, "{var:?}");
            assert_eq!(var.iter().filter(|x| **x == 0.0).count(), 3, "{var:?}");
        }
        let mode = s.dist.mode().value();
        assert_eq!(mode.dims(), &[3, 12]);
    }
    assert_eq!(obs.features().dims(), vec![12, 12 + 5]);
}

#[test]
fn the_straight_through_sample_carries_the_probabilities_gradient_into_every_parameter() {
    for divergence in [DivergenceKind::Kl, DivergenceKind::Hellinger] {
        gradients_reach_every_parameter(RssmConfig {
            divergence,
            ..small(0.01)
        });
    }
}

fn gradients_reach_every_parameter(c: RssmConfig) {
    let mut store = ParamStore::new();
    let (m, e, a, mut r) = observe_small(&c, &mut store);
    let tape = Tape::new(&store);
    tape.set_nan_check(true);
    let obs = m.observe(tape.constant(e), tape.constant(a), None, &mut r);
    // The features alone: every parameter is reached through the one-hot samples' gradient.
    let loss = obs.features().square().mean() + m.divergence_loss(&obs).loss;
    let g = tape.backward(loss).expect("finite gradients");
    for id in store.ids() {
        let grad = g.param(id).expect("every parameter gets a gradient");
        assert!(grad.all_finite());
        assert!(grad.data().iter().any(|v| *v != 0.0), "{}", store.name(id));
    }
}

#[test]
fn unimix_puts_a_floor_under_every_class() {
    let u = 0.01;
    let c = small(u);
    let mut store = ParamStore::new();
    let (m, e, a, mut r) = observe_small(&c, &mut store);
    // Push the prior head to extreme logits: without the mixture some classes would get ~0.
    let w = m.img3.weight;
    store.set(w, store.get(w).map(|v| v * 400.0));
    let tape = Tape::new(&store);
    let obs = m.observe(tape.constant(e), tape.constant(a), None, &mut r);
    let floor = u / c.classes as f32;
    let mut smallest = f32::INFINITY;
    for s in &obs.prior {
        let p = s.dist.categorical_logits().unwrap().softmax().value();
        for var in p.data().chunks_exact(c.classes) {
            assert!((var.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            smallest = var.iter().fold(smallest, |m, v| m.min(*v));
        }
    }
    assert!(smallest >= floor * (1.0 - 1e-4), "{smallest} < {floor}");
    assert!(
        smallest < 2.0 * floor,
        "the logits were extreme: {smallest}"
    );
}

/// The divergence's loss on fixed prior and posterior logits, and its gradients into each.
fn divergence_grads(c: &RssmConfig) -> (f32, Tensor, Tensor) {
    let store = ParamStore::new();
    let m = Rssm::new(c, &mut ParamStore::new(), "rssm", &mut rng(0));
    let tape = Tape::new(&store);
    let sk = c.stoch * c.classes;
    let q = tape.leaf(nn::gradcheck::rand_tensor(&[6, sk], -2.0, 2.0, 5));
    let p = tape.leaf(nn::gradcheck::rand_tensor(&[6, sk], -2.0, 2.0, 6));
    let lat = |logits| rssm::Latent::Categorical {
        logits,
        classes: c.classes,
    };
    let l = m.divergence(&lat(q), &lat(p)).loss;
    let lv = l.item();
    let g = tape.backward(l).unwrap();
    (lv, g.wrt(q).unwrap().clone(), g.wrt(p).unwrap().clone())
}

#[test]
fn kl_balancing_splits_the_gradient_between_prior_and_posterior() {
    let plain = small(0.0);
    let (l0, gq0, gp0) = divergence_grads(&plain);
    let (l1, gq1, gp1) = divergence_grads(&RssmConfig {
        kl_balance: Some(0.8),
        ..plain
    });
    assert!((l0 - l1).abs() < 1e-5, "same value: {l0} vs {l1}");
    assert!(
        gq1.max_abs_diff(&gq0.map(|v| 0.2 * v)) < 1e-6,
        "posterior gets 1 − α"
    );
    assert!(
        gp1.max_abs_diff(&gp0.map(|v| 0.8 * v)) < 1e-6,
        "prior gets α"
    );
}

#[test]
fn free_bits_per_step_clamp_rows_not_the_mean() {
    // A threshold between the smallest and the largest row's KL: the mean-first clamp (V1/V2)
    // passes every row's gradient, the per-row clamp (V3) silences the rows below it.
    let base = RssmConfig {
        free_nats: Some(0.0),
        ..small(0.0)
    };
    let (l, _, _) = divergence_grads(&base);
    let free = RssmConfig {
        free_nats: Some(l * 0.9),
        ..base
    };
    let (_, gq_avg, _) = divergence_grads(&free);
    let (l_step, gq_step, _) = divergence_grads(&RssmConfig {
        free_avg: false,
        ..free
    });
    let sk = base.stoch * base.classes;
    let zero_rows = |g: &Tensor| {
        g.data()
            .chunks_exact(sk)
            .filter(|r| r.iter().all(|v| *v == 0.0))
            .count()
    };
    assert_eq!(zero_rows(&gq_avg), 0);
    let silent = zero_rows(&gq_step);
    assert!(silent > 0 && silent < 6, "{silent} rows clamped");
    assert!(l_step > l * 0.9, "per-row clamping only raises the mean");
}

#[test]
fn settings_no_rssm_has_are_refused_by_name() {
    for (c, needle) in [
        (
            RssmConfig {
                divergence: DivergenceKind::Dcd,
                ..small(0.0)
            },
            "dcd",
        ),
        (
            RssmConfig {
                divergence: DivergenceKind::W2Squared,
                ..small(0.0)
            },
            "w2_squared",
        ),
        (
            RssmConfig {
                classes: 1,
                ..small(0.0)
            },
            "classes",
        ),
        (small(1.0), "unimix"),
        (
            RssmConfig {
                unimix: 0.01,
                ..RssmConfig::default()
            },
            "unimix",
        ),
        (
            RssmConfig {
                stoch: 0,
                ..RssmConfig::default()
            },
            "stoch",
        ),
    ] {
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains(needle), "{err}");
    }
    assert!(dreamerv2().validate().is_ok());
    assert!(RssmConfig::default().validate().is_ok());
    let hellinger = RssmConfig {
        divergence: DivergenceKind::Hellinger,
        cell: CellKind::Ls3c,
        ..small(0.01)
    };
    assert!(hellinger.validate().is_ok());
    let c: RssmConfig =
        serde_json::from_str(r#"{"latent": "categorical", "classes": 16, "unimix": 0.01}"#)
            .unwrap();
    assert_eq!(
        (c.latent, c.stoch_dim()),
        (LatentKind::Categorical, 30 * 16)
    );
}
