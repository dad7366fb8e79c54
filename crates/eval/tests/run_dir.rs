//! The run directory: round trip, truncated and malformed lines, the done marker.

mod common;

use std::io::Write;

use common::scratch_dir;
use eval::{peak, EpisodeMetrics, EvalError, EvalRecord, Peak, RunDir};
use serde::{Deserialize, Serialize};

#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct TrainMetrics {
    step: u64,
    reward_loss: f32,
}

fn episode(seed: u64, progress: f32) -> EpisodeMetrics {
    EpisodeMetrics {
        seed,
        progress,
        laps: progress as u32,
        lap_times: vec![12.5; progress as usize],
        collision: progress < 1.0,
        mean_speed: 3.0,
        time: 40.0,
        steps: 1334,
        total_reward: 100.0 * progress,
    }
}

fn record(step: u64, progress: f32) -> EvalRecord {
    EvalRecord {
        step,
        progress,
        episodes: vec![episode(0, progress), episode(1, progress)],
    }
}

fn append_raw(path: &std::path::Path, text: &str) {
    let mut f = std::fs::OpenOptions::new().append(true).open(path).unwrap();
    f.write_all(text.as_bytes()).unwrap();
}

#[test]
fn round_trip() {
    let root = scratch_dir("roundtrip").join("run");
    let config = "seed = 3\n[env]\naction_repeat = 3\n";
    let run = RunDir::create(&root, config).unwrap();
    assert!(run.checkpoints_dir().is_dir());
    assert!(!run.is_done());
    assert!(
        run.read_eval().unwrap().records.is_empty(),
        "no eval.jsonl yet"
    );

    let metrics: Vec<TrainMetrics> = (0..4)
        .map(|i| TrainMetrics {
            step: 1000 * i,
            reward_loss: 1.0 / (i + 1) as f32,
        })
        .collect();
    for m in &metrics {
        run.append_metrics(m).unwrap();
    }
    let evals = [record(0, 0.2), record(5000, 1.4), record(10000, 1.4)];
    for e in &evals {
        run.append_eval(e).unwrap();
    }
    std::fs::write(run.checkpoints_dir().join("step-0000010000.bin"), b"x").unwrap();
    std::fs::write(run.checkpoints_dir().join("step-0000005000.bin"), b"x").unwrap();
    run.mark_done("finished at 10000 steps\n").unwrap();

    let run = RunDir::open(&root).unwrap();
    assert_eq!(run.config().unwrap(), config);
    let read = run.read_metrics::<TrainMetrics>().unwrap();
    assert_eq!((read.records, read.truncated), (metrics, None));
    assert_eq!(run.read_eval().unwrap().records, evals);
    assert_eq!(
        peak(&run.eval_curve().unwrap()),
        Some(Peak {
            step: 5000,
            progress: 1.4
        })
    );
    let names: Vec<String> = run
        .checkpoints()
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["step-0000005000.bin", "step-0000010000.bin"]);
    assert!(run.is_done());
    assert_eq!(
        std::fs::read_to_string(run.done_path()).unwrap(),
        "finished at 10000 steps\n"
    );

    // Resuming with the same configuration works, with another one it does not.
    RunDir::create(&root, config).unwrap();
    assert!(matches!(
        RunDir::create(&root, "seed = 4\n"),
        Err(EvalError::ConfigMismatch { .. })
    ));
    assert!(matches!(
        RunDir::open(root.join("checkpoints")),
        Err(EvalError::NotARunDir { .. })
    ));
}

#[test]
fn truncated_last_line_is_tolerated_and_repaired() {
    let run = RunDir::create(scratch_dir("truncated"), "").unwrap();
    run.append_eval(&record(0, 0.5)).unwrap();
    run.append_eval(&record(1000, 0.7)).unwrap();
    // A writer killed in the middle of the third line.
    let full = serde_json::to_string(&record(2000, 0.9)).unwrap();
    append_raw(&run.eval_path(), &full[..full.len() / 2]);

    let read = run.read_eval().unwrap();
    assert_eq!(read.records.len(), 2);
    assert_eq!(read.truncated, Some(3));

    // The next append cuts the torn line off instead of gluing onto it.
    run.append_eval(&record(3000, 1.1)).unwrap();
    let read = run.read_eval().unwrap();
    let steps: Vec<u64> = read.records.iter().map(|r| r.step).collect();
    assert_eq!((steps, read.truncated), (vec![0, 1000, 3000], None));
}

#[test]
fn complete_record_missing_only_its_newline_is_kept() {
    let run = RunDir::create(scratch_dir("newline"), "").unwrap();
    run.append_metrics(&TrainMetrics {
        step: 0,
        reward_loss: 1.0,
    })
    .unwrap();
    append_raw(&run.metrics_path(), r#"{"step":1,"reward_loss":0.5}"#);
    let read = run.read_metrics::<TrainMetrics>().unwrap();
    assert_eq!((read.records.len(), read.truncated), (2, None));
    run.append_metrics(&TrainMetrics {
        step: 2,
        reward_loss: 0.25,
    })
    .unwrap();
    let steps: Vec<u64> = run
        .read_metrics::<TrainMetrics>()
        .unwrap()
        .records
        .iter()
        .map(|m| m.step)
        .collect();
    assert_eq!(steps, [0, 1, 2]);
}

#[test]
fn malformed_line_elsewhere_is_an_error_naming_file_and_line() {
    let run = RunDir::create(scratch_dir("malformed"), "").unwrap();
    run.append_eval(&record(0, 0.5)).unwrap();
    append_raw(&run.eval_path(), "{\"step\": oops}\n");
    run.append_eval(&record(2000, 0.9)).unwrap();
    let err = run.read_eval().unwrap_err();
    match &err {
        EvalError::Malformed { path, line, .. } => {
            assert_eq!(path, &run.eval_path());
            assert_eq!(*line, 2);
        }
        other => panic!("{other}"),
    }
    let text = err.to_string();
    assert!(text.contains("eval.jsonl:2"), "{text}");

    // A terminated last line was written completely: if it is malformed, that is an error too.
    let run = RunDir::create(scratch_dir("malformed-last"), "").unwrap();
    append_raw_create(&run.eval_path(), "{\"step\": 1\n");
    assert!(matches!(
        run.read_eval(),
        Err(EvalError::Malformed { line: 1, .. })
    ));
}

fn append_raw_create(path: &std::path::Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

#[test]
fn a_run_of_made_up_records_is_marked_synthetic_and_a_real_one_is_not() {
    let root = scratch_dir("synthetic");
    let real = RunDir::create(root.join("real"), "seed = 0\n").unwrap();
    assert_eq!(real.synthetic().unwrap(), None);
    let made_up = RunDir::create(root.join("made-up"), "seed = 0\n").unwrap();
    made_up
        .mark_synthetic("cargo xtask ablate --demo\n")
        .unwrap();
    let reopened = RunDir::open(made_up.path()).unwrap();
    assert_eq!(
        reopened.synthetic().unwrap().as_deref(),
        Some("cargo xtask ablate --demo")
    );
    // A marker that cannot be read is an error naming it, not a real run.
    std::fs::remove_file(real.synthetic_path()).ok();
    std::fs::create_dir(real.synthetic_path()).unwrap();
    let err = real.synthetic().unwrap_err().to_string();
    assert!(err.contains("SYNTHETIC"), "{err}");
}
