//! End-to-end tests of the sweep with a fake `dreamer`: a shell script that writes a run directory
//! the way the real binary's contract says (config.toml, metrics.jsonl, eval.jsonl, done).

use std::path::{Path, PathBuf};
use std::process::Command;

use super::*;

/// A fresh directory per test: tests run in parallel threads of one process.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-ablate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The fake binary. It keeps the real contract's rules (an existing run directory without
/// `--resume` is an error; `--resume` needs one; `--set` with `--resume` is an error), records each call's `--resume` and `--threads`
/// in `<run>/invocations`, logs 12 rounds with a reward-loss spike at round 11 and an
/// evaluation curve peaking at round 8, marks its made-up records `SYNTHETIC`, and fails for
/// seed 13.
const FAKE_DREAMER: &str = r#"#!/bin/sh
out= resume=0 seed= steps=1200 threads= sets=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --resume) resume=1; shift ;;
    --set) sets=1; shift 2 ;;
    *) shift ;;
  esac
done
echo "fake dreamer: out=$out resume=$resume"
if [ "$seed" = 13 ]; then echo "seed 13 always fails" >&2; exit 1; fi
if [ -e "$out" ] && [ "$resume" = 0 ]; then echo "$out exists; use --resume" >&2; exit 3; fi
if [ "$resume" = 1 ] && [ ! -d "$out" ]; then echo "nothing to resume" >&2; exit 4; fi
if [ "$resume" = 1 ] && [ "$sets" = 1 ]; then echo "--set cannot change a run being resumed" >&2; exit 5; fi
mkdir -p "$out/checkpoints"
echo "resume=$resume threads=$threads" >> "$out/invocations"
echo "the fake dreamer of xtask's ablate tests" > "$out/SYNTHETIC"
[ -f "$out/config.toml" ] || echo "seed = $seed" > "$out/config.toml"
: > "$out/metrics.jsonl"
: > "$out/eval.jsonl"
for i in 1 2 3 4 5 6 7 8 9 10 11 12; do
  step=$((i * steps / 12))
  r=1.0
  [ "$i" = 11 ] && r=5.0
  echo "{\"step\":$step,\"train_steps\":$i,\"wall_s\":$i.0,\"fps\":1.0,\"loss\":{\"loss/image\":1.0,\"loss/reward\":$r,\"loss/cont\":0.1,\"diag/div\":1.0,\"loss/model\":2.0,\"loss/actor\":0.5,\"loss/value\":0.5}}" >> "$out/metrics.jsonl"
  p=$i
  [ "$i" -gt 8 ] && p=4
  echo "{\"step\":$step,\"progress\":0.$p,\"episodes\":[]}" >> "$out/eval.jsonl"
done
echo finished > "$out/done"
"#;

/// Writes the fake binary and a config file into `dir`.
fn setup(dir: &Path) -> (PathBuf, PathBuf) {
    let bin = dir.join("dreamer");
    std::fs::write(&bin, FAKE_DREAMER).unwrap();
    Command::new("chmod").arg("+x").arg(&bin).status().unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(&config, "[train]\nsteps = 1200\n").unwrap();
    (bin, config)
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// A run directory written by hand: `done` or not, with one metrics line.
fn premade(dir: &Path, done: bool) {
    std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
    std::fs::write(dir.join("config.toml"), "seed = 0\n").unwrap();
    std::fs::write(
        dir.join("metrics.jsonl"),
        "{\"step\":600,\"wall_s\":60.0,\"loss\":{\"reward\":1.0}}\n",
    )
    .unwrap();
    if done {
        std::fs::write(dir.join("done"), "made by the test\n").unwrap();
    }
}

#[test]
fn rerun_skips_done_runs_and_resumes_interrupted_ones() {
    let dir = temp_dir("resume");
    let (bin, config) = setup(&dir);
    let out = dir.join("sweep");
    let only = "input=lidar,cell=gru,divergence=kl,track=austria";
    let args = strings(&[
        "--only",
        only,
        "--seeds",
        "3",
        "--out",
        "sweep",
        "--config",
        "tiny.toml",
        "--jobs",
        "2",
        "--budget",
        "1200",
    ]);
    premade(&out.join("lidar-gru-kl-austria-s0"), true);
    premade(&out.join("lidar-gru-kl-austria-s1"), false);
    run_with(&args, &dir, Some(&bin)).unwrap();

    let calls = |seed: u64| {
        std::fs::read_to_string(out.join(format!("lidar-gru-kl-austria-s{seed}/invocations")))
            .unwrap_or_default()
    };
    let threads = (std::thread::available_parallelism().map_or(1, |n| n.get()) / 2).max(1);
    assert_eq!(calls(0), "", "a done run was started again");
    assert_eq!(calls(1), format!("resume=1 threads={threads}\n"));
    assert_eq!(calls(2), format!("resume=0 threads={threads}\n"));
    // The output of each run is kept in its directory; no live log is left behind.
    let log = std::fs::read_to_string(out.join("lidar-gru-kl-austria-s2/log.txt")).unwrap();
    assert!(log.contains("fake dreamer: out="), "{log}");
    assert!(!out.join("logs/lidar-gru-kl-austria-s2.log").exists());

    // The report has Figure 4 to 6's tables for Austria: peak 0.8 at step 800, one spike each.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Figure 4"), "{report}");
    assert!(report.contains("### austria"));
    let row = report.lines().find(|l| l.starts_with("| lidar |")).unwrap();
    assert!(row.contains("| 3/3 |"), "{row}");
    assert!(row.contains("0.800"), "{row}");
    assert!(row.contains("| 800 |"), "{row}");
    assert!(
        row.ends_with("| 2 |"),
        "two fresh runs with one spike each: {row}"
    );
    assert!(out.join("plots/figure4-austria.svg").exists());
    assert!(out.join("plots/figure4-austria.png").exists());
    // The fake's runs are made up: the report and the plot say so.
    assert!(
        report.contains("**SYNTHETIC DATA:** 2 of these runs"),
        "{report}"
    );
    assert!(report.contains("### austria (SYNTHETIC DATA)"), "{report}");
    let svg = std::fs::read_to_string(out.join("plots/figure4-austria.svg")).unwrap();
    assert!(svg.contains("SYNTHETIC DATA — Figure 4"));

    // A second run has nothing to do and starts nothing.
    run_with(&args, &dir, Some(&bin)).unwrap();
    assert_eq!(calls(2), format!("resume=0 threads={threads}\n"));

    // Another configuration into the same directory is refused.
    std::fs::write(&config, "[train]\nsteps = 99\n").unwrap();
    let err = run_with(&args, &dir, Some(&bin)).unwrap_err().to_string();
    assert!(err.contains("another configuration"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_run_does_not_stop_the_others() {
    let dir = temp_dir("fail");
    let (bin, _) = setup(&dir);
    let args = strings(&[
        "--only",
        "figure4,track=columbia,input=polarbarchart,seed=12|13",
        "--seeds",
        "14",
        "--out",
        "sweep",
        "--config",
        "tiny.toml",
        "--jobs",
        "1",
    ]);
    let err = run_with(&args, &dir, Some(&bin)).unwrap_err().to_string();
    assert!(err.contains("1 of 2 runs failed"), "{err}");
    assert!(err.contains("polarbarchart-gru-kl-columbia-s13"), "{err}");
    let out = dir.join("sweep");
    assert!(out.join("polarbarchart-gru-kl-columbia-s12/done").exists());
    // The failed run never made its directory: its log stays under logs/ and says why.
    let log =
        std::fs::read_to_string(out.join("logs/polarbarchart-gru-kl-columbia-s13.log")).unwrap();
    assert!(log.contains("seed 13 always fails"), "{log}");
    assert!(out.join("report.md").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_truncated_last_metrics_line_is_tolerated() {
    let dir = temp_dir("torn");
    let run = grid(1).remove(0);
    let rd = dir.join(run.name());
    premade(&rd, false);
    let mut m = std::fs::read_to_string(rd.join("metrics.jsonl")).unwrap();
    m += "{\"step\":1200,\"wall_s\":120.0,\"loss\":{\"reward\":1.1}}\n{\"step\":1800,\"wal";
    std::fs::write(rd.join("metrics.jsonl"), m).unwrap();
    std::fs::write(
        rd.join("eval.jsonl"),
        "{\"step\":600,\"progress\":0.5,\"episodes\":[]}\n{\"st",
    )
    .unwrap();
    let s = Summary::read(&run, &rd);
    assert!(s.error.is_none(), "{:?}", s.error);
    assert_eq!(s.reward_loss, [(600, 1.0), (1200, 1.1)]);
    assert_eq!(s.last, Some((1200, 120.0)));
    assert_eq!(s.curve.len(), 1);
    assert_eq!(s.state, State::Interrupted);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dry_run_measures_speed_from_finished_runs() {
    let dir = temp_dir("speed");
    let out = dir.join("sweep");
    assert_eq!(measured_speed(&out), None);
    premade(&out.join("lidar-gru-kl-austria-s0"), true);
    premade(&out.join("lidar-gru-kl-columbia-s0"), true);
    premade(&out.join("lidar-gru-kl-treitlstrasse-s0"), false);
    // Two finished runs of 600 steps in 60 s each; the unfinished one does not count.
    assert_eq!(measured_speed(&out), Some((10.0, 2)));
    // A dry run writes nothing, not even the sweep's metadata.
    let (bin, _) = setup(&dir);
    let args = strings(&[
        "--out",
        "sweep",
        "--config",
        "tiny.toml",
        "--dry-run",
        "--executor",
        "slurm",
    ]);
    run_with(&args, &dir, Some(&bin)).unwrap();
    assert!(!out.join("ablate.json").exists() && !out.join("ablate.sbatch").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Whether a Slurm cluster answers here: `sbatch` on PATH and a node up.
fn slurm_up() -> bool {
    let sbatch = Command::new("sbatch").arg("--version").output();
    let sinfo = Command::new("sinfo").args(["-h", "-o", "%T"]).output();
    matches!(sbatch, Ok(o) if o.status.success())
        && matches!(sinfo, Ok(o) if String::from_utf8_lossy(&o.stdout)
            .lines()
            .any(|l| matches!(l.trim().trim_end_matches('*'), "idle" | "mixed" | "allocated")))
}

/// The Slurm smoke test: a 2-run sweep through `sbatch` with the fake binary; both results must
/// arrive in the shared run directory. `.ci/slurm-setup.sh` brings up a single-node cluster first;
/// where there is none the test says so and passes.
#[test]
fn slurm_smoke_two_runs_through_sbatch() {
    if !slurm_up() {
        eprintln!(
            "SKIPPED: slurm_smoke: no sbatch on PATH or no Slurm node up (.ci/slurm-setup.sh)"
        );
        return;
    }
    let dir = temp_dir("slurm");
    let (bin, _) = setup(&dir);
    let args = strings(&[
        "--only",
        "figure4,track=austria,input=lidar|polarbarchart",
        "--out",
        "sweep",
        "--config",
        "tiny.toml",
        "--executor",
        "slurm",
        "--slurm-cpus",
        "1",
        "--slurm-mem",
        "100M",
        "--slurm-time",
        "00:05:00",
        "--slurm-poll",
        "1",
        "--budget",
        "600",
    ]);
    run_with(&args, &dir, Some(&bin)).unwrap();
    let out = dir.join("sweep");
    for name in ["lidar-gru-kl-austria-s0", "polarbarchart-gru-kl-austria-s0"] {
        assert!(
            out.join(name).join("done").exists(),
            "{name} has no done marker"
        );
        let calls = std::fs::read_to_string(out.join(name).join("invocations")).unwrap();
        assert_eq!(calls, "resume=0 threads=1\n");
        assert!(out.join(name).join("log.txt").exists());
    }
    let script = std::fs::read_to_string(out.join("ablate.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1"));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| polarbarchart | 1/1 |"), "{report}");
    eprintln!("slurm_smoke: both runs arrived through sbatch");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn user_tracks_run_under_their_file_name_with_an_absolute_path() {
    let dir = temp_dir("user-track");
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    // A 6 m x 4 m ellipse centreline, 1.7 m wide, in the f1tenth_racetracks CSV format.
    let mut csv = String::from("# x_m,y_m,w_tr_right_m,w_tr_left_m\n");
    for k in 0..200 {
        let a = k as f32 / 200.0 * std::f32::consts::TAU;
        csv += &format!("{:.4},{:.4},0.8,0.9\n", 6.0 * a.cos(), 4.0 * a.sin());
    }
    std::fs::write(dir.join("maps/oval.csv"), csv).unwrap();

    let track = grid_track("maps/oval.csv", None, &dir).unwrap();
    let path = dir.join("maps/oval.csv").display().to_string();
    assert_eq!(
        (track.name.as_str(), track.arg.as_str()),
        ("oval", path.as_str())
    );
    let runs = grid::grid_on(std::slice::from_ref(&track), 1);
    assert_eq!(runs.len(), 18);
    assert_eq!(runs[0].name(), "lidar-gru-kl-oval-s0");
    let job = Job {
        dir: dir.join("sweep").join(runs[0].name()),
        run: runs[0].clone(),
        resume: false,
    };
    let settings = Settings {
        bin: "dreamer".into(),
        config: "tiny.toml".into(),
        budget: None,
        threads: 1,
        grid_keys: true,
    };
    let a = exec::args(&job, &settings);
    let k = a.iter().position(|x| x == "--track").unwrap();
    assert_eq!(a[k + 1], path);
    assert!(!a.contains(&"--start".to_string()));

    assert!(Filter::parse_on("track=oval", std::slice::from_ref(&track)).is_ok());
    let err = Filter::parse_on("track=austria", std::slice::from_ref(&track)).unwrap_err();
    assert!(err.to_string().contains("known: oval"), "{err}");
    // Shipped names stay names; --start beside them is refused; a missing file is named.
    assert_eq!(grid_track("columbia", None, &dir).unwrap().arg, "columbia");
    assert!(grid_track("columbia", Some("0,0,0"), &dir).is_err());
    let err = grid_track("maps/missing.csv", None, &dir).unwrap_err();
    assert!(err.to_string().contains("missing.csv"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn demo_runs_are_made_up_marked_synthetic_and_never_written_over_a_run() {
    let dir = temp_dir("demo");
    let args = strings(&["--demo", "--only", "figure4,track=austria", "--out", "demo"]);
    run_with(&args, &dir, None).unwrap();
    let out = dir.join("demo");
    for input in ["lidar", "lidaroccupancy", "polarbarchart"] {
        let run = out.join(format!("{input}-gru-kl-austria-s0"));
        let rd = eval::RunDir::open(&run).unwrap();
        assert_eq!(rd.synthetic().unwrap().as_deref(), Some(demo::ORIGIN));
        assert!(rd.is_done());
        let curve = rd.eval_curve().unwrap();
        assert_eq!(curve.len(), 20);
        assert_eq!(curve.last().unwrap().step, demo::DEFAULT_BUDGET);
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("**SYNTHETIC DATA:** 3 of these runs"),
        "{report}"
    );
    let svg = std::fs::read_to_string(out.join("plots/figure4-austria.svg")).unwrap();
    assert!(svg.contains("SYNTHETIC DATA — Figure 4: input representations"));
    // The same command draws the same curves.
    let first = std::fs::read(out.join("lidar-gru-kl-austria-s0/eval.jsonl")).unwrap();
    let mut elsewhere = args.clone();
    *elsewhere.last_mut().unwrap() = "again".to_string();
    run_with(&elsewhere, &dir, None).unwrap();
    let again = std::fs::read(dir.join("again/lidar-gru-kl-austria-s0/eval.jsonl")).unwrap();
    assert_eq!(first, again);
    // A second demo into the same directory is refused and changes nothing.
    let err = run_with(&args, &dir, None).unwrap_err().to_string();
    assert!(err.contains("lidar-gru-kl-austria-s0 exists"), "{err}");
    assert_eq!(
        std::fs::read(out.join("lidar-gru-kl-austria-s0/eval.jsonl")).unwrap(),
        first
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_report_of_real_runs_is_not_marked_synthetic() {
    let dir = temp_dir("real");
    let out = dir.join("sweep");
    premade(&out.join("lidar-gru-kl-austria-s0"), true);
    let only = "figure4,track=austria,input=lidar";
    let args = strings(&["--report", "--only", only, "--out", "sweep"]);
    run_with(&args, &dir, None).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("### austria\n"), "{report}");
    assert!(!report.contains("SYNTHETIC"), "{report}");
    let svg = std::fs::read_to_string(out.join("plots/figure4-austria.svg")).unwrap();
    assert!(svg.contains("Figure 4: input representations") && !svg.contains("SYNTHETIC"));
    std::fs::remove_dir_all(&dir).unwrap();
}
