//! The Dreamer family as configs of one agent: DreamerV2's presets build the paper's RSSM, a tiny
//! DreamerV2 run (categorical latents, KL balancing, slow critic) learns, resumes exactly, and
//! settings no member has are refused by name; so do DreamerV3's (symlog, two-hot heads, return
//! normalisation, LayerNorm + SiLU, the slow-critic regulariser).

mod common;

use dreamer_agent::{Agent, DreamerConfig};
use rssm::LatentKind;

/// DreamerV2's parts on the `debug` preset's sizes (the slow critic copied every 3 updates, so a
/// short run copies it many times).
const V2_DEBUG: [&str; 9] = [
    "model.obs=lidar",
    "rssm.latent=categorical",
    "rssm.stoch=4",
    "rssm.classes=4",
    "rssm.cell=gru",
    "rssm.divergence=kl",
    "rssm.kl_balance=0.8",
    "rssm.free_nats=0.1",
    "train.slow_value_every=3",
];

/// DreamerV3's parts on the `debug` preset's sizes.
const V3_DEBUG: [&str; 25] = [
    "model.obs=lidar",
    "model.pcont_scale=1.0",
    "heads.act=silu",
    "heads.layer_norm=true",
    "heads.reward=two_hot",
    "heads.value=two_hot",
    "heads.bins=41",
    "heads.symlog_vectors=true",
    "rssm.latent=categorical",
    "rssm.stoch=4",
    "rssm.classes=4",
    "rssm.cell=gru",
    "rssm.divergence=kl",
    "rssm.unimix=0.01",
    "rssm.act=silu",
    "rssm.layer_norm=true",
    "rssm.kl_balance=0.8333333",
    "rssm.kl_scale=0.6",
    "rssm.free_nats=0.1",
    "rssm.free_avg=false",
    "train.slow_value_every=1",
    "train.slow_value_fraction=0.02",
    "train.slow_value_bootstrap=false",
    "train.slow_value_reg=1.0",
    "train.return_norm=percentile",
];

fn rssm_params(agent: &Agent) -> usize {
    let wm = &agent.world_model;
    wm.rssm
        .param_counts(&agent.store)
        .iter()
        .map(|(_, n)| n)
        .sum()
}

#[test]
fn dreamerv2_presets_build_the_papers_rssm_and_a_slow_critic() {
    let v2 = DreamerConfig::load("dreamerv2", &[]).unwrap();
    assert_eq!(v2.rssm.latent, LatentKind::Categorical);
    let agent = Agent::new(&v2, common::austria(), 0).unwrap();
    assert_eq!(
        rssm_params(&agent),
        5_379_848,
        "the paper's DreamerV2 count"
    );
    let slow = agent.behavior.slow.as_ref().expect("a slow critic");
    assert_eq!((slow.every, slow.fraction), (100, 1.0));
    let same =
        |a: nn::ParamId, b: nn::ParamId| agent.store.get(a).data() == agent.store.get(b).data();
    for (s, v) in slow
        .head
        .net
        .layers
        .iter()
        .zip(&agent.behavior.value.net.layers)
    {
        assert!(same(s.weight, v.weight), "starts as a copy of the value");
    }
    let [model, _, value] = agent.param_counts();
    let slow_params: usize = agent
        .store
        .ids_with_prefix("slow_value/")
        .iter()
        .map(|&id| agent.store.get(id).numel())
        .sum();
    assert_eq!(
        slow_params, value,
        "the slow critic mirrors the value network"
    );
    assert!(model > 5_379_848);

    let cpu = DreamerConfig::load("dreamerv2-cpu", &[]).unwrap();
    let agent = Agent::new(&cpu, common::austria(), 0).unwrap();
    assert_eq!(
        rssm_params(&agent),
        1_154_648,
        "V2's continuous-control sizes"
    );
    let occupancy = DreamerConfig::load("dreamerv2-cpu", &["model.obs=lidaroccupancy".into()]);
    assert!(occupancy.is_ok());
}

#[test]
fn a_tiny_dreamerv2_run_learns_its_world_model() {
    let metrics = common::tiny_run_metrics("v2-loss", &V2_DEBUG);
    let mean_of_last = |key: &str| {
        metrics[metrics.len() - 3..]
            .iter()
            .map(|r| r.loss[key])
            .sum::<f32>()
            / 3.0
    };
    // −ln N(x; μ, 1) over 1080 rays is at least 1080·ln √(2π): what is learned is the excess.
    let floor = 1080.0 * 0.918_938_5;
    let first = metrics[0].loss["loss/image"] - floor;
    let last = mean_of_last("loss/image") - floor;
    assert!(
        last < 0.5 * first,
        "reconstruction loss above its floor {first} → {last}"
    );
    // The KL between 4-class categoricals is at most 4·ln 4 per step.
    assert!(mean_of_last("diag/div") <= 4.0 * 4f32.ln() + 1e-3);
}

#[test]
fn a_dreamerv2_run_resumes_exactly_slow_critic_included() {
    common::assert_resume_matches_uninterrupted("v2-resume", &V2_DEBUG);
}

#[test]
fn dreamerv3_presets_build_normed_two_hot_heads_and_a_return_normaliser() {
    for preset in ["dreamerv3", "dreamerv3-cpu"] {
        let v3 = DreamerConfig::load(preset, &[]).unwrap();
        let agent = Agent::new(&v3, common::austria(), 0).unwrap();
        let b = &agent.behavior;
        assert_eq!(b.value.bins.as_ref().map(Vec::len), Some(255), "{preset}");
        assert_eq!(
            agent.world_model.reward.bins.as_ref().map(Vec::len),
            Some(255)
        );
        assert!(
            b.return_norm.is_some()
                && !b.slow_bootstrap
                && b.value_scales.get("value/slowreg") == Some(&1.0)
        );
        let slow = b.slow.as_ref().expect("a slow critic");
        assert_eq!((slow.every, slow.fraction), (1, 0.02));
        assert!(agent.world_model.rssm.norms.is_some());
        assert_eq!(
            b.value.net.norms.len(),
            2,
            "{preset}: a norm per hidden layer"
        );
        // The release's optimisers: the world model's ε and clip apart from the behaviour's.
        assert_eq!(agent.model_opt.config.eps, 1e-8, "{preset}");
        assert_eq!(agent.actor_opt.config.eps, 1e-5);
        assert_eq!(agent.value_opt.config.eps, 1e-5);
        assert_eq!(v3.train.model_grad_clip, Some(1000.0));
        // The two-hot outputs start at zero: every value and reward prediction is 0.
        let out = b.value.net.layers.last().unwrap();
        assert!(agent.store.get(out.weight).data().iter().all(|w| *w == 0.0));
    }
    let v3 = DreamerConfig::load("dreamerv3", &[]).unwrap();
    let agent = Agent::new(&v3, common::austria(), 0).unwrap();
    // 2023 `small` at E = 1080 with per-layer norms: docs/dreamer-family.md sets it beside the
    // paper's 2,669,072 (algorithms.md §1.5).
    assert_eq!(rssm_params(&agent), DREAMERV3_RSSM_PARAMS);
    let cpu = DreamerConfig::load("dreamerv3-cpu", &[]).unwrap();
    // No penalty on the actor's pre-tanh means, as in the release: unscaled beside the
    // normalised objective it failed the learn-check (docs/dreamer-family.md).
    assert_eq!(cpu.train.actor_mean_reg, 0.0);
    let agent = Agent::new(&cpu, common::austria(), 0).unwrap();
    // dreamerv2-cpu's 1,154,648 with each of three hidden layers trading H biases for 2H norms.
    assert_eq!(rssm_params(&agent), 1_154_648 + 3 * 200);
}

/// Our DreamerV3 preset's RSSM (deter = hidden = 512, 32 × 32, E = 1080, A = 2, LayerNorm
/// without the normed layers' biases, a plain GRU).
const DREAMERV3_RSSM_PARAMS: usize = 4_232_192;

#[test]
fn a_tiny_dreamerv3_run_learns_its_world_model_and_scales_its_returns() {
    let metrics = common::tiny_run_metrics("v3-loss", &V3_DEBUG);
    let mean_of = |rows: &[dreamer_agent::train::MetricsRecord], key: &str| {
        rows.iter().map(|r| r.loss[key]).sum::<f32>() / rows.len() as f32
    };
    // The symlog-MSE reconstruction has no floor: it falls towards 0.
    let first = mean_of(&metrics[..3], "loss/image");
    let last = mean_of(&metrics[metrics.len() - 3..], "loss/image");
    assert!(last < 0.5 * first, "symlog reconstruction {first} → {last}");
    let reward_first = mean_of(&metrics[..3], "loss/reward");
    let reward_last = mean_of(&metrics[metrics.len() - 3..], "loss/reward");
    assert!(
        reward_last < reward_first,
        "two-hot reward loss {reward_first} → {reward_last}"
    );
    // Two-hot over 41 bins starts at ln 41 (a zero output layer is uniform).
    assert!((metrics[0].loss["loss/reward"] - 41f32.ln()).abs() < 0.05);
    let scaled: Vec<f32> = metrics
        .iter()
        .filter_map(|r| r.loss.get("diag/return_scale").copied())
        .collect();
    assert!(!scaled.is_empty() && scaled.iter().all(|s| *s >= 1.0));
}

#[test]
fn a_dreamerv3_run_resumes_exactly_return_norm_included() {
    common::assert_resume_matches_uninterrupted("v3-resume", &V3_DEBUG);
}

#[test]
fn settings_no_member_of_the_family_has_are_refused_by_name() {
    for (sets, needles) in [
        (vec!["rssm.divergence=dcd"], ["rssm", "dcd"]),
        (vec!["rssm.unimix=1.5"], ["rssm", "unimix"]),
        (vec!["rssm.classes=1"], ["rssm", "classes"]),
        (vec!["rssm.deter=0"], ["rssm", "deter"]),
        (
            vec!["train.slow_value_fraction=0"],
            ["slow_value_fraction", "(0, 1]"],
        ),
        (vec!["heads.bins=1"], ["heads.bins", "at least 2"]),
        (vec!["heads.bin_range=0"], ["heads.bin_range", "positive"]),
        (vec!["heads.reward=gamma"], ["reward", "two_hot"]),
        (
            vec!["train.return_norm_decay=1"],
            ["return_norm_decay", "[0, 1)"],
        ),
        (
            vec!["train.slow_value_every=0", "train.slow_value_reg=1"],
            ["slow_value_reg", "slow critic"],
        ),
    ] {
        let sets: Vec<String> = sets.into_iter().map(String::from).collect();
        let e = DreamerConfig::load("dreamerv2-cpu", &sets)
            .unwrap_err()
            .to_string();
        for n in needles {
            assert!(e.contains(n), "{e}");
        }
    }
    let e = DreamerConfig::load("cpu", &["rssm.unimix=0.01".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("unimix") && e.contains("categorical"), "{e}");
}
