//! The Dreamer family as configs of one agent: DreamerV2's presets build the paper's RSSM, a tiny
//! DreamerV2 run (categorical latents, KL balancing, slow critic) learns, resumes exactly, and
//! settings no member has are refused by name.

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
    for (s, v) in slow.net.layers.iter().zip(&agent.behavior.value.layers) {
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
    let first = metrics[0].loss["image"] - floor;
    let last = mean_of_last("image") - floor;
    assert!(
        last < 0.5 * first,
        "reconstruction loss above its floor {first} → {last}"
    );
    // The KL between 4-class categoricals is at most 4·ln 4 per step.
    assert!(mean_of_last("div") <= 4.0 * 4f32.ln() + 1e-3);
}

#[test]
fn a_dreamerv2_run_resumes_exactly_slow_critic_included() {
    common::assert_resume_matches_uninterrupted("v2-resume", &V2_DEBUG);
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
