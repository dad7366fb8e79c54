//! Table 5's tests: the paper's rows, user tracks, learned rows filled from records.

use super::cells::{is_built, paper_rows};
use super::render::{csv, markdown};
use super::sources::{fill_learned, learned_curves, sources_markdown, LearnedDirs};
use super::*;
use crate::classical::TRACKS;

#[test]
fn paper_table_has_every_row_in_order() {
    let tracks: Vec<String> = TRACKS.iter().map(|t| t.to_string()).collect();
    let rows = paper_rows(&tracks).unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r.method.as_str()).collect();
    assert_eq!(
        names,
        [
            "dreamerv1+lidar",
            "dreamerv1+lidaroccupancy",
            "dreamerv2+lidar",
            "dreamerv2+lidaroccupancy",
            "dreamerv3+lidar",
            "dreamerv3+lidaroccupancy",
            "mbpo",
            "pilco",
            "d4pg",
            "mpo",
            "ppo",
            "sac",
            "proposed method",
        ]
    );
    assert!(rows.iter().all(|r| r.family != "other"));
    // Built methods without a run say so; only the unbuilt ones are "not implemented".
    for r in &rows {
        let built = is_built(&r.method);
        assert_eq!(r.status == "not run", built, "{}", r.method);
        assert_eq!(r.status == "not implemented", !built, "{}", r.method);
    }
    assert!(rows.iter().all(|r| r.ours.iter().all(Option::is_none)));
    let austria = rows[0].paper[0].as_ref().unwrap();
    assert_eq!(
        (austria.step.as_str(), austria.progress.as_str()),
        ("2963040", "1.1557")
    );
}

#[test]
fn user_track_columns_carry_no_paper_numbers() {
    let tracks = vec!["columbia".to_string(), "my_lab".to_string()];
    let rows = paper_rows(&tracks).unwrap();
    let sac = rows.iter().find(|r| r.method == "sac").unwrap();
    assert_eq!(sac.paper.len(), 2);
    // The paper's Columbia cell moves to column 0; the user track has none.
    assert_eq!(sac.paper[0].as_ref().unwrap().progress, "2.0048");
    assert!(sac.paper[1].is_none());
    let md = markdown(
        &tracks,
        &rows,
        &[],
        &EvalProtocol::default(),
        None,
        &[],
        0.0,
    );
    assert!(md.contains("My_lab progress (ours)") && !md.contains("Austria"));
    assert_eq!(
        csv(&tracks, &rows)
            .lines()
            .next()
            .unwrap()
            .split(',')
            .count(),
        3 + 2 * 10
    );
}

#[test]
fn model_free_and_dreamerv2_records_fill_their_rows_and_list_their_runs() {
    let root = std::env::temp_dir().join(format!("xtask-table5-mf-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dirs = LearnedDirs {
        trained: Some(root.join("trained")),
        ablate: Some(root.join("ablate")),
        dreamer: root.join("dreamer"),
        model_free: root.join("model-free"),
        model_based: root.join("model-based"),
    };
    let run = dirs.model_free.join("ppo-columbia-s0");
    std::fs::create_dir_all(&run).unwrap();
    let write = |name: &str, text: &str| std::fs::write(run.join(name), text).unwrap();
    write(
        "config.toml",
        "algo = \"ppo\"\n[env]\naction_repeat = 4\nphysics_dt = 0.01\n",
    );
    write(
        "invocations.jsonl",
        "{\"provenance\":{\"unix_time\":1},\"track\":\"columbia\",\"seed\":0}\n",
    );
    write(
        "eval.jsonl",
        "{\"step\":500,\"progress\":0.3,\"episodes\":[]}\n\
         {\"step\":1000,\"progress\":1.2,\"episodes\":[]}\n",
    );
    // A DreamerV2 record (categorical latents) fills its own row, not DreamerV1's.
    let v2 = dirs.dreamer.join("dreamerv2-lidar-austria-s0");
    std::fs::create_dir_all(&v2).unwrap();
    let write_v2 = |name: &str, text: &str| std::fs::write(v2.join(name), text).unwrap();
    write_v2(
        "config.toml",
        "[env]\naction_repeat = 3\nphysics_dt = 0.01\n[model]\nobs = \"lidar\"\n\
         [rssm]\nlatent = \"categorical\"\ncell = \"gru\"\ndivergence = \"kl\"\n",
    );
    write_v2(
        "invocations.jsonl",
        "{\"track\":\"austria\",\"seed\":0,\"unix_time\":5}\n",
    );
    write_v2(
        "eval.jsonl",
        "{\"step\":2000,\"progress\":0.7,\"episodes\":[]}\n",
    );
    // A newer run of the same row that `--budget` trained replaces it; an older one would not.
    let newer = dirs
        .trained
        .as_ref()
        .unwrap()
        .join("dreamerv2-lidar-austria-s0");
    std::fs::create_dir_all(&newer).unwrap();
    for name in ["config.toml", "invocations.jsonl", "eval.jsonl"] {
        let text = std::fs::read_to_string(v2.join(name)).unwrap();
        let text = text.replace("\"unix_time\":5", "\"unix_time\":9");
        let text = text.replace("\"progress\":0.7", "\"progress\":0.9");
        std::fs::write(newer.join(name), text).unwrap();
    }
    // Model-free runs that `--budget` trained compete the same way: a newer SAC run fills its
    // row, an older PPO run does not replace the record above.
    let trained = dirs.trained.as_ref().unwrap();
    for (name, algo, time, progress) in [
        ("sac-columbia-s0", "sac", 9, 0.8),
        ("ppo-columbia-s0", "ppo", 0, 1.9),
    ] {
        let dir = trained.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for file in ["config.toml", "invocations.jsonl", "eval.jsonl"] {
            let text = std::fs::read_to_string(run.join(file)).unwrap();
            let text = text
                .replace("\"ppo\"", &format!("\"{algo}\""))
                .replace("\"unix_time\":1", &format!("\"unix_time\":{time}"))
                .replace("\"progress\":1.2", &format!("\"progress\":{progress}"));
            std::fs::write(dir.join(file), text).unwrap();
        }
    }
    let tracks = vec!["austria".to_string(), "columbia".to_string()];
    let learned = learned_curves(&dirs, &tracks).unwrap();
    let mut rows = paper_rows(&tracks).unwrap();
    let sources = fill_learned(&mut rows, &learned, &tracks);
    let row = |m: &str| rows.iter().find(|r| r.method == m).unwrap();
    // "step at peak / progress at peak" of method `m` on track `t`.
    let cell = |m: &str, t: usize| {
        let c = row(m).ours[t].as_ref().unwrap();
        format!("{} / {}", c.step, c.progress)
    };
    assert_eq!(row("dreamerv2+lidar").status, "trained (seed 0)");
    assert_eq!(cell("dreamerv2+lidar", 0), "6000 / 0.9000");
    let dv2_source = sources
        .iter()
        .find(|s| s.method == "dreamerv2+lidar")
        .unwrap();
    assert_eq!(dv2_source.dir, newer);
    assert_eq!(row("dreamerv1+lidar").status, "not run");
    let dv2_curves = learned
        .curves
        .iter()
        .find(|m| m.method == "dreamerv2+lidar")
        .unwrap();
    assert_eq!(dv2_curves.style.dash, eval::plot::Dash::Dashed);
    let ppo = row("ppo");
    assert_eq!(ppo.status, "trained (seed 0)");
    assert!(ppo.ours[0].is_none());
    // Action repeat 4 at 0.01 s: the peak at 1000 agent steps is 4000 simulator steps.
    assert_eq!(cell("ppo", 1), "4000 / 1.2000");
    assert_eq!(row("sac").status, "trained (seed 0)");
    assert_eq!(cell("sac", 1), "4000 / 0.8000");
    for m in ["d4pg", "mpo", "proposed method"] {
        assert_eq!(row(m).status, "not run", "{m}");
    }
    assert_eq!(row("mbpo").status, "not run");
    assert_eq!(row("dreamerv3+lidar").status, "not run");
    let mut found: Vec<(&str, &str)> = sources
        .iter()
        .map(|s| (s.method.as_str(), s.track.as_str()))
        .collect();
    found.sort();
    assert_eq!(
        found,
        [
            ("dreamerv2+lidar", "austria"),
            ("ppo", "columbia"),
            ("sac", "columbia")
        ]
    );
    let source = |m: &str| &sources.iter().find(|s| s.method == m).unwrap().dir;
    assert_eq!(source("ppo"), &run);
    assert_eq!(source("sac"), &trained.join("sac-columbia-s0"));
    assert!(sources_markdown(&sources).contains("ppo-columbia-s0"));
    let ppo_curves = learned.curves.iter().find(|m| m.method == "ppo").unwrap();
    assert_eq!(ppo_curves.style.dash, eval::plot::Dash::Dotted);
    std::fs::remove_dir_all(&root).unwrap();
}

/// A `pilco train` record fills the PILCO row in simulator steps (its action repeat of 5); a
/// model-free record in the same folder is not read as PILCO.
#[test]
fn pilco_records_fill_the_pilco_row() {
    let root = std::env::temp_dir().join(format!("xtask-table5-pilco-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dirs = LearnedDirs {
        trained: None,
        ablate: None,
        dreamer: root.join("dreamer"),
        model_free: root.join("model-free"),
        model_based: root.join("model-based"),
    };
    let pilco =
        "[env]\naction_repeat = 5\nphysics_dt = 0.01\n[state]\n[cost]\n[learn]\nhorizon = 40\n";
    record_run(
        &dirs.model_based.join("pilco-columbia-s0"),
        pilco,
        "columbia",
        0,
        10,
        &[(433, 0.1), (553, 1.25), (1633, 1.725)],
    );
    record_run(
        &dirs.model_based.join("not-pilco"),
        "algo = \"ppo\"\n",
        "austria",
        0,
        20,
        &[(100, 2.0)],
    );
    let tracks = vec!["austria".to_string(), "columbia".to_string()];
    let learned = learned_curves(&dirs, &tracks).unwrap();
    let mut rows = paper_rows(&tracks).unwrap();
    fill_learned(&mut rows, &learned, &tracks);
    let row = rows.iter().find(|r| r.method == "pilco").unwrap();
    assert_eq!(row.status, "trained (seed 0)");
    assert!(row.ours[0].is_none(), "no PILCO run on Austria");
    let cell = row.ours[1].as_ref().unwrap();
    assert_eq!(
        (cell.step.as_str(), cell.progress.as_str()),
        ("8165", "1.7250")
    );
    assert!(rows.iter().find(|r| r.method == "ppo").unwrap().ours[0].is_none());
    std::fs::remove_dir_all(&root).unwrap();
}

/// A minimal run directory: `config`, one invocation of `seed` on `track` at `time`, and
/// evaluations `(agent step, progress)`.
fn record_run(
    dir: &std::path::Path,
    config: &str,
    track: &str,
    seed: u64,
    time: u64,
    evals: &[(u64, f32)],
) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("config.toml"), config).unwrap();
    std::fs::write(
        dir.join("invocations.jsonl"),
        format!("{{\"track\":\"{track}\",\"seed\":{seed},\"unix_time\":{time}}}\n"),
    )
    .unwrap();
    let lines: String = evals
        .iter()
        .map(|(s, p)| format!("{{\"step\":{s},\"progress\":{p},\"episodes\":[]}}\n"))
        .collect();
    std::fs::write(dir.join("eval.jsonl"), lines).unwrap();
}

#[test]
fn cells_with_several_seeds_print_the_mean_its_interval_and_the_seed_count() {
    let root = std::env::temp_dir().join(format!("xtask-table5-seeds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dirs = LearnedDirs {
        trained: None,
        ablate: Some(root.join("ablate")),
        dreamer: root.join("dreamer"),
        model_free: root.join("model-free"),
        model_based: root.join("model-based"),
    };
    // PPO on Austria: three seeds of one configuration, and a seed 3 made with another one.
    let ppo = "algo = \"ppo\"\n[env]\naction_repeat = 2\nphysics_dt = 0.01\n";
    for (seed, peak) in [(0, 1.0), (1, 2.0), (2, 1.5)] {
        let dir = dirs.model_free.join(format!("ppo-austria-s{seed}"));
        record_run(&dir, ppo, "austria", seed, 10, &[(1000 * (seed + 1), peak)]);
    }
    let other = format!("{ppo}[ppo]\nlr = 1.0\n");
    record_run(
        &dirs.model_free.join("ppo-austria-s3"),
        &other,
        "austria",
        3,
        10,
        &[(10, 9.0)],
    );
    // The proposed method from the ablation sweep: seeds 0 and 1 on Columbia.
    let cfg = "[env]\naction_repeat = 3\n";
    for (seed, peak) in [(0, 0.5), (1, 0.7)] {
        let dir = dirs
            .ablate
            .as_ref()
            .unwrap()
            .join(format!("polarbarchart-ls3c-dcd-columbia-s{seed}"));
        record_run(&dir, cfg, "columbia", seed, 10, &[(100, peak)]);
    }
    // SAC: seed 0 only.
    let sac = "algo = \"sac\"\n";
    record_run(
        &dirs.model_free.join("sac-austria-s0"),
        sac,
        "austria",
        0,
        10,
        &[(100, 0.25)],
    );

    let tracks = vec!["austria".to_string(), "columbia".to_string()];
    let learned = learned_curves(&dirs, &tracks).unwrap();
    let mut rows = paper_rows(&tracks).unwrap();
    let sources = fill_learned(&mut rows, &learned, &tracks);
    let row = |m: &str| rows.iter().find(|r| r.method == m).unwrap();
    let ppo_cell = row("ppo").ours[0].clone().unwrap();
    // Steps in simulator steps: 2000, 4000, 6000 at action repeat 2; seed 3 left out.
    assert_eq!(
        (
            ppo_cell.step.as_str(),
            ppo_cell.progress.as_str(),
            ppo_cell.seeds
        ),
        ("4000", "1.5000", Some(3))
    );
    assert!(
        ppo_cell.step_text().starts_with("4,000 ± ") && ppo_cell.step_text().ends_with(" (n=3)")
    );
    assert_eq!(row("ppo").status, "trained (n seeds)");
    let proposed = row("proposed method").ours[1].clone().unwrap();
    assert_eq!(
        (proposed.progress.as_str(), proposed.seeds),
        ("0.6000", Some(2))
    );
    assert_eq!(
        proposed.step_half,
        Some(0.0),
        "both seeds peak at step 100 x 3"
    );
    let sac_cell = row("sac").ours[0].clone().unwrap();
    assert_eq!(sac_cell.progress_text(), "0.2500 (n=1)");
    assert_eq!(row("sac").status, "trained (seed 0)");
    // Every seed's run is listed among the sources.
    let ppo_runs = sources.iter().filter(|s| s.method == "ppo").count();
    assert_eq!(ppo_runs, 3);
    // A transfer record of the seed-0 PPO run's policy on Austria fills its racecar_gym cell;
    // the seed-0 policy's unseen-track entry (Columbia, where PPO has no run) and a seed-1
    // policy's do not.
    let transfer_dir = root.join("fidelity");
    std::fs::create_dir_all(&transfer_dir).unwrap();
    let policy = |run: &str| dirs.model_free.join(run).join("policy");
    let record = format!(
        r#"{{"policies": {{
            "s0": {{"path": "{}", "tracks": {{"austria": {{"racecar_gym": {{"summary":
                {{"progress": 0.484, "crashes": 5, "episodes": 5}}}}}},
                "columbia": {{"racecar_gym": {{"summary":
                {{"progress": 1.5, "crashes": 0, "episodes": 5}}}}}}}}}},
            "s1": {{"path": "{}", "tracks": {{"austria": {{"racecar_gym": {{"summary":
                {{"progress": 0.3, "crashes": 1, "episodes": 5}}}}}}}}}}}}}}"#,
        policy("ppo-austria-s0").display(),
        policy("ppo-austria-s1").display()
    );
    std::fs::write(transfer_dir.join("transfer_ppo.json"), record).unwrap();
    let transfers = racecar_gym::TransferRecords::read(&transfer_dir).unwrap();
    racecar_gym_cells(&mut rows, &learned, &tracks, &transfers);
    let row = |m: &str| rows.iter().find(|r| r.method == m).unwrap();
    let gym = &row("ppo").racecar_gym;
    assert_eq!(
        gym[0].as_ref().map(|g| g.text()).as_deref(),
        Some("0.4840 (5/5 crash)")
    );
    assert!(gym[1].is_none(), "no Columbia run of ppo: {gym:?}");
    let md = markdown(
        &tracks,
        &rows,
        &[],
        &EvalProtocol::default(),
        None,
        &[],
        0.0,
    );
    assert!(md.contains("| 0.2500 (n=1) |"), "{md}");
    assert!(md.contains("Austria progress (racecar_gym)"), "{md}");
    assert!(md.contains("| 0.4840 (5/5 crash) |"), "{md}");
    assert!(md.contains("1.5000 ± "), "{md}");
    let table = csv(&tracks, &rows);
    let ppo_line = table.lines().find(|l| l.starts_with("ppo,")).unwrap();
    let fields: Vec<&str> = ppo_line.split(',').collect();
    // method, family, status, then Austria: ours step, ours progress, paper x2, seeds, halves.
    assert_eq!(&fields[3..5], ["4000", "1.5000"]);
    assert_eq!(fields[7], "3");
    assert!(!fields[8].is_empty() && !fields[9].is_empty());
    assert_eq!(&fields[10..13], ["0.4840", "5", "5"]);
    std::fs::remove_dir_all(&root).unwrap();
}
