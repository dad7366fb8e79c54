//! Tests of reading training records: simulators, seeds, families, step units.

use super::*;

#[test]
fn the_simulator_of_a_run_comes_from_its_config() {
    let root = std::env::temp_dir().join(format!("xtask-records-sim-{}", std::process::id()));
    let (old, new) = (root.join("old"), root.join("new"));
    for d in [&old, &new] {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(old.join("config.toml"), "[env]\naction_repeat = 3\n").unwrap();
    let resolved = format!(
        "[env]\nwalls = \"mesh\"\n[env.vehicle]\n{}",
        toml::to_string(&racing_sim::vehicle::VehicleParams::default()).unwrap()
    );
    std::fs::write(new.join("config.toml"), resolved).unwrap();
    assert_eq!(simulator_of(&old), "f1tenth_gym, raster");
    assert_eq!(simulator_of(&new), "racecar_gym, mesh");
    assert_eq!(simulator_of(&root.join("missing")), "?");
    std::fs::remove_dir_all(&root).ok();
}

fn run(root: &Path, name: &str, obs: &str, track: &str, seed: u64, time: u64, peak: f32) {
    let dir = root.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!(
            "[env]\nphysics_dt = 0.01\naction_repeat = 3\n[model]\nobs = \"{obs}\"\n\
             [rssm]\ncell = \"ls3c\"\ndivergence = \"dcd\"\n"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("invocations.jsonl"),
        format!("{{\"track\":\"{track}\",\"seed\":{seed},\"unix_time\":{time}}}\n"),
    )
    .unwrap();
    std::fs::write(
        dir.join("eval.jsonl"),
        format!(
            "{{\"step\":1000,\"progress\":0.2,\"episodes\":[]}}\n\
             {{\"step\":2000,\"progress\":{peak},\"episodes\":[]}}\n"
        ),
    )
    .unwrap();
}

#[test]
fn the_newest_seed0_run_of_a_method_counts_in_simulator_steps() {
    let root = std::env::temp_dir().join(format!("xtask-records-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    run(&root, "old", "polarbarchart", "columbia", 0, 100, 0.5);
    run(&root, "new", "polarbarchart", "columbia", 0, 200, 1.7);
    run(&root, "seed1", "polarbarchart", "columbia", 1, 300, 2.5);
    run(&root, "other-method", "lidar", "columbia", 0, 300, 2.5);
    run(
        &root,
        "other-track",
        "polarbarchart",
        "spielberg",
        0,
        300,
        2.5,
    );
    std::fs::create_dir_all(root.join("not-a-run")).unwrap();
    let tracks = vec!["austria".to_string(), "columbia".to_string()];
    let found = newest_seed0(&root, &tracks, Family::Dreamer).unwrap();
    assert_eq!(found.len(), 1);
    let r = &found[0];
    assert_eq!(
        (r.method, r.track.as_str()),
        ("proposed method", "columbia")
    );
    assert!(r.dir.ends_with("new"));
    assert_eq!(
        r.curve.iter().map(|p| p.step).collect::<Vec<_>>(),
        [3000, 6000]
    );
    assert_eq!(r.curve[1].progress, 1.7);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn other_seeds_share_the_seed0_runs_configuration() {
    let root = std::env::temp_dir().join(format!("xtask-records-seeds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    run(&root, "s0", "polarbarchart", "columbia", 0, 100, 0.5);
    run(&root, "s1-old", "polarbarchart", "columbia", 1, 100, 0.6);
    run(&root, "s1-new", "polarbarchart", "columbia", 1, 200, 0.7);
    run(&root, "s2", "polarbarchart", "columbia", 2, 100, 0.8);
    run(
        &root,
        "s2-other-track",
        "polarbarchart",
        "austria",
        2,
        300,
        0.9,
    );
    // Seed 3 was made with another configuration: not the same row's seed.
    run(&root, "s3", "polarbarchart", "columbia", 3, 100, 0.9);
    let config = root.join("s3/config.toml");
    let text = std::fs::read_to_string(&config).unwrap() + "[train]\nsteps = 5\n";
    std::fs::write(&config, text).unwrap();
    let tracks = vec!["columbia".to_string()];
    let seed0 = newest_seed0(&root, &tracks, Family::Dreamer)
        .unwrap()
        .remove(0);
    let others = other_seeds(&seed0).unwrap();
    let found: Vec<(u64, f32)> = others
        .iter()
        .map(|r| (r.seed, r.curve[1].progress))
        .collect();
    assert_eq!(found, [(1, 0.7), (2, 0.8)]);
    std::fs::remove_dir_all(&root).unwrap();
}

/// A `model-free train` run of `algo` on `track` (seed `seed`, started at `time`), action
/// repeat 2 at 0.01 s, with evaluations at 1000 and 2000 agent steps peaking at `peak`.
fn model_free_run(
    root: &Path,
    name: &str,
    algo: &str,
    track: &str,
    seed: u64,
    time: u64,
    peak: f32,
) {
    let dir = root.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!(
            "algo = \"{algo}\"\n[env]\nphysics_dt = 0.01\naction_repeat = 2\n\
             [run]\nsteps = 2000\n[{algo}]\nlr = 0.0003\n"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("invocations.jsonl"),
        format!(
            "{{\"provenance\":{{\"argv\":[],\"cwd\":\"\",\"git_commit\":\"x\",\
             \"git_dirty\":false,\"unix_time\":{time}}},\"track\":\"{track}\",\
             \"seed\":{seed},\"budget\":2000,\"resumed_from\":null}}\n"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("eval.jsonl"),
        format!(
            "{{\"step\":1000,\"progress\":{peak},\"episodes\":[]}}\n\
             {{\"step\":2000,\"progress\":0.1,\"episodes\":[]}}\n"
        ),
    )
    .unwrap();
}

#[test]
fn model_free_runs_are_found_by_their_algo_and_only_in_their_family() {
    let root = std::env::temp_dir().join(format!("xtask-records-mf-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    model_free_run(&root, "sac-1-old", "sac", "austria", 0, 100, 0.3);
    // Newer, though listed after the old one: the invocation time decides.
    model_free_run(&root, "sac-2-new", "sac", "austria", 0, 200, 0.4);
    model_free_run(&root, "ppo", "ppo", "austria", 0, 150, 0.9);
    model_free_run(&root, "ppo-seed1", "ppo", "austria", 1, 300, 2.0);
    model_free_run(&root, "a2c", "a2c", "austria", 0, 300, 2.0);
    // A dreamer run in the same directory is not a model-free record, and vice versa.
    run(&root, "dreamer", "polarbarchart", "austria", 0, 300, 2.5);
    let tracks = vec!["austria".to_string()];
    let mut found = newest_seed0(&root, &tracks, Family::ModelFree).unwrap();
    found.sort_by_key(|r| r.method);
    let methods: Vec<&str> = found.iter().map(|r| r.method).collect();
    assert_eq!(methods, ["ppo", "sac"]);
    assert!(found[1].dir.ends_with("sac-2-new"));
    // Action repeat 2 at 0.01 s: 2 simulator steps per agent step.
    assert_eq!(
        found[0].curve.iter().map(|p| p.step).collect::<Vec<_>>(),
        [2000, 4000]
    );
    assert_eq!(found[0].curve[0].progress, 0.9);
    let dreamer = newest_seed0(&root, &tracks, Family::Dreamer).unwrap();
    assert_eq!(dreamer.len(), 1);
    assert_eq!(dreamer[0].method, "proposed method");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn categorical_latents_name_dreamerv2_or_v3_rows_and_gaussian_ones_the_ablation_rows() {
    let method = |text: &str| Family::Dreamer.method_of(&text.parse().unwrap());
    let cfg = |obs: &str, latent: &str, cell: &str, div: &str| {
        format!(
            "[model]\nobs = \"{obs}\"\n[rssm]\nlatent = \"{latent}\"\ncell = \"{cell}\"\n\
             divergence = \"{div}\"\n"
        )
    };
    assert_eq!(
        method(&cfg("lidar", "categorical", "gru", "kl")),
        Some("dreamerv2+lidar")
    );
    assert_eq!(
        method(&cfg("lidaroccupancy", "categorical", "gru", "kl")),
        Some("dreamerv2+lidaroccupancy")
    );
    let v3 = |obs: &str, value: &str, norm: &str| {
        let c = cfg(obs, "categorical", "gru", "kl");
        format!("{c}[heads]\nvalue = \"{value}\"\n[train]\nreturn_norm = \"{norm}\"\n")
    };
    assert_eq!(
        method(&v3("lidar", "two_hot", "percentile")),
        Some("dreamerv3+lidar")
    );
    assert_eq!(
        method(&v3("lidaroccupancy", "two_hot", "percentile")),
        Some("dreamerv3+lidaroccupancy")
    );
    assert_eq!(
        method(&v3("lidar", "normal", "none")),
        Some("dreamerv2+lidar")
    );
    assert_eq!(method(&v3("lidar", "two_hot", "none")), None, "a mixture");
    assert_eq!(method(&cfg("lidar", "categorical", "ls3c", "kl")), None);
    assert_eq!(
        method(&cfg("polarbarchart", "categorical", "gru", "kl")),
        None
    );
    assert_eq!(
        method(&cfg("lidar", "gaussian", "gru", "kl")),
        Some("dreamerv1+lidar")
    );
    // Resolved before `latent` was a key: Gaussian.
    let old = "[model]\nobs = \"lidar\"\n[rssm]\ncell = \"gru\"\ndivergence = \"kl\"\n";
    assert_eq!(method(old), Some("dreamerv1+lidar"));
}

#[test]
fn action_repeat_and_physics_step_set_the_conversion() {
    let of = |text: &str| sim_steps_per_agent_step(&text.parse().unwrap());
    assert!((of("[env]\naction_repeat = 4\n") - 4.0).abs() < 1e-6);
    let s = of("[env]\naction_repeat = 2\nphysics_dt = 0.02\n");
    assert!((s - 4.0).abs() < 1e-9, "{s}");
    // Keys it lacks take the simulator's defaults (3 x 0.01 s).
    assert!((of("x = 1\n") - 3.0).abs() < 1e-6);
}
