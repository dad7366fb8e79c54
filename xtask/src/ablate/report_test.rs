//! Tests of the report's statistics, aggregate and claims on run directories written by hand.

use std::path::Path;

use super::*;

/// A finished run directory: reward losses per round (10 updates of 0.2 s each), evaluations
/// `(agent step, progress)` of 4 episodes each, `crashed` of them collisions in every evaluation.
fn fake_run(dir: &Path, loss: &[f64], evals: &[(u64, f32)], crashed: usize) {
    std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
    std::fs::write(dir.join("config.toml"), "[env]\naction_repeat = 3\n").unwrap();
    let metrics: String = loss
        .iter()
        .enumerate()
        .map(|(i, l)| {
            format!(
                "{{\"step\":{},\"train_steps\":{},\"wall_s\":1.0,\"loss\":{{\"reward\":{l}}},\"time\":{{\"train_s\":2.0}}}}\n",
                100 * (i + 1),
                10 * (i + 1)
            )
        })
        .collect();
    std::fs::write(dir.join("metrics.jsonl"), metrics).unwrap();
    let episode = |crash: bool| {
        format!(
            "{{\"seed\":0,\"progress\":0.5,\"laps\":0,\"lap_times\":[],\"collision\":{crash},\
             \"mean_speed\":1.0,\"time\":40.0,\"steps\":10,\"total_reward\":1.0}}"
        )
    };
    let evals: String = evals
        .iter()
        .map(|(step, p)| {
            let episodes: Vec<String> = (0..4).map(|k| episode(k < crashed)).collect();
            format!(
                "{{\"step\":{step},\"progress\":{p},\"episodes\":[{}]}}\n",
                episodes.join(",")
            )
        })
        .collect();
    std::fs::write(dir.join("eval.jsonl"), evals).unwrap();
    std::fs::write(dir.join("done"), "made by the test\n").unwrap();
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir =
        std::env::temp_dir().join(format!("xtask-ablate-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The first report line that starts with `prefix` after each of `headings` in turn.
fn line_after<'a>(report: &'a str, headings: &[&str], prefix: &str) -> &'a str {
    let mut start = 0;
    for h in headings {
        start += report[start..]
            .find(h)
            .unwrap_or_else(|| panic!("no {h:?} in {report}"));
    }
    report[start..]
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no {prefix:?} after {headings:?}"))
}

/// The introduction of the tables over seeds.
const OVER_SEEDS: &str = "\nOver seeds (finished runs;";

#[test]
fn the_report_gives_intervals_first_laps_crashes_an_aggregate_and_verdicts() {
    let dir = temp_dir("stats");
    let out = dir.join("sweep");
    let flat = vec![1.0; 12];
    for track in ["austria", "columbia"] {
        for seed in 0..3u64 {
            let s = seed as f32 * 0.05;
            // polarbarchart learns a lap by 2000 steps; lidar never does; lidaroccupancy is
            // between them and overlaps polarbarchart.
            let pbc = [(1000, 0.6 + s), (2000, 1.2 + s), (3000, 1.4 + s)];
            let lidar = [(1000, 0.1 + s), (2000, 0.2 + s), (3000, 0.3 + s)];
            // The same runs as polarbarchart's in reverse seed order: no difference at all.
            let occ = [(1000, 0.7 - s), (2000, 1.3 - s), (3000, 1.5 - s)];
            let name = |input: &str| out.join(format!("{input}-gru-kl-{track}-s{seed}"));
            fake_run(&name("polarbarchart"), &flat, &pbc, 1);
            fake_run(&name("lidar"), &flat, &lidar, 4);
            fake_run(&name("lidaroccupancy"), &flat, &occ, 2);
        }
        // The proposed configuration with two seeds only.
        for seed in 0..2 {
            let dir = out.join(format!("polarbarchart-ls3c-dcd-{track}-s{seed}"));
            fake_run(&dir, &flat, &[(1000, 1.5), (2000, 1.6)], 0);
        }
    }
    let args: Vec<String> = [
        "--report",
        "--seeds",
        "3",
        "--only",
        "track=austria|columbia",
        "--out",
        "sweep",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    run_with(&args, &dir, None).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        !report.contains("SYNTHETIC"),
        "hand-made runs without the marker are real"
    );

    let fig4 = ["## Figure 4", OVER_SEEDS];
    let pbc = line_after(
        &report,
        &fig4,
        "| polarbarchart | 1.000 [1.000, 1.000] (n=3) |",
    );
    // AUC progress of seed 0 is (0.6 + 1.2 + 1.4) / 3 = 1.067; the seed mean 1.117.
    assert!(pbc.contains("| 1.117 ["), "{pbc}");
    assert!(
        pbc.contains("| 3/3 reached: 2k [2k, 2k] (n=3) agent steps (6k sim steps) |"),
        "{pbc}"
    );
    assert!(pbc.contains("| 25 % [25, 25] (n=3) |"), "{pbc}");
    // 0.2 s per update.
    assert!(pbc.contains("| 0.200 [0.200, 0.200] (n=3) |"), "{pbc}");
    let lidar = line_after(&report, &fig4, "| lidar | ");
    assert!(
        lidar.contains("| 0/3 reached |") && lidar.contains("| 100 % "),
        "{lidar}"
    );
    // The first table keeps its columns, with the step at peak in simulator steps beside it.
    let runs_row = line_after(&report, &["## Figure 4"], "| polarbarchart | 3/3 |");
    assert!(runs_row.contains("| 9000 | 3000 | 0 |"), "{runs_row}");

    // Figure 4's aggregate over both tracks: six runs pooled.
    let agg = line_after(
        &report,
        &["## Figure 4", "### Across tracks"],
        "| polarbarchart |",
    );
    assert!(agg.contains("(n=6)") && agg.contains('['), "{agg}");

    // The claims: polarbarchart clearly beats lidar, overlaps lidaroccupancy; the proposed
    // configuration has two seeds.
    let claims = &report[report.find("## The paper's claims").unwrap()..];
    assert!(claims.contains("Verdict rule"), "{claims}");
    let claim1 = claims.lines().find(|l| l.starts_with("**(i)")).unwrap();
    assert!(
        claim1.contains("polarbarchart − lidar in AUC progress"),
        "{claim1}"
    );
    let (vs_lidar, vs_occ) =
        claim1.split_at(claim1.find("polarbarchart − lidaroccupancy").unwrap());
    assert!(vs_lidar.contains("**supported**"), "{vs_lidar}");
    assert!(vs_occ.contains("**not separable at 3 seeds**"), "{vs_occ}");
    // The proposed configuration is in no figure: its own section shows it beside lidar-gru-kl.
    let headline = ["## The proposed configuration", "### columbia", OVER_SEEDS];
    let proposed = line_after(&report, &headline, "| polarbarchart-ls3c-dcd (proposed) |");
    assert!(
        proposed.contains("| 1.550 [1.550, 1.550] (n=2) |"),
        "{proposed}"
    );
    assert!(report.contains(
        "Seeds done: polarbarchart-ls3c-dcd (proposed) 2/3, lidar-gru-kl (DreamerV1 + lidar) 3/3."
    ));
    let claim4 = claims.lines().find(|l| l.starts_with("**(iv)")).unwrap();
    assert!(claim4.contains("**not enough seeds (n=2)**"), "{claim4}");
    assert!(claims.lines().any(|l| l.starts_with("**(ii)")));
    // The PNG plot has its seed band.
    let svg = std::fs::read_to_string(out.join("plots/figure4-austria.svg")).unwrap();
    assert!(svg.contains("<polygon"), "no band in the plot");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn one_seed_shows_its_value_and_n1_never_an_interval() {
    let dir = temp_dir("one-seed");
    let out = dir.join("sweep");
    fake_run(
        &out.join("lidar-gru-kl-austria-s0"),
        &[2.0; 12],
        &[(1000, 0.4), (2000, 0.9)],
        2,
    );
    let args: Vec<String> = [
        "--report",
        "--only",
        "figure4,track=austria,input=lidar",
        "--out",
        "sweep",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    run_with(&args, &dir, None).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let row = line_after(&report, &[OVER_SEEDS], "| lidar |");
    assert_eq!(
        row,
        "| lidar | 2.000 (n=1) | 0.0 (n=1) | 0.650 (n=1) | 0.900 (n=1) | not reached (n=1) | 50 % (n=1) | 0.200 (n=1) |"
    );
    let claim = report.lines().find(|l| l.starts_with("**(i)")).unwrap();
    assert!(
        claim.contains("no finished runs of both arms yet"),
        "{claim}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
