//! Pieces the integration tests share: scratch directories, the Austria track, and replaying a
//! committed policy's recorded evaluation episode.

#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::sync::Arc;

use dreamer_agent::{DreamerConfig, EvalAction};
use eval::EpisodeMetrics;
use racing_sim::Track;

/// A fresh (removed, not created) directory under the temp dir for test `tag` of suite `suite`.
pub fn scratch(suite: &str, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{suite}-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The shipped Austria track, loaded once per test binary.
pub fn austria() -> Arc<Track> {
    static TRACK: std::sync::OnceLock<Arc<Track>> = std::sync::OnceLock::new();
    TRACK
        .get_or_init(|| Arc::new(Track::load("austria").expect("austria")))
        .clone()
}

/// A committed record's evaluation of seed 0 acting `mean`, as its `eval-policy-<track>.txt`
/// prints it: `(progress, mean speed)` as text, and the line they came from.
pub fn recorded_seed0(run: &Path, track: &str) -> ([String; 2], String) {
    let text = std::fs::read_to_string(run.join(format!("eval-policy-{track}.txt"))).unwrap();
    let mean = text.split(" acting mean:").nth(1).expect("a mean section");
    let line = mean
        .lines()
        .find(|l| l.contains("seed   0:"))
        .expect("seed 0")
        .to_string();
    let numbers: Vec<String> = line
        .split([' ', ','])
        .filter(|w| w.parse::<f32>().is_ok() && w.contains('.'))
        .map(str::to_string)
        .collect();
    assert_eq!(numbers.len(), 2, "{line}");
    ([numbers[0].clone(), numbers[1].clone()], line)
}

/// The committed record `run` (relative to `experiments/results/dreamer`) with its config.
pub fn committed(run: &str) -> (PathBuf, DreamerConfig) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments/results/dreamer")
        .join(run);
    let ckpt = dreamer_agent::checkpoint::resolve(&dir).unwrap();
    let config = dreamer_agent::checkpoint::config(&ckpt).unwrap();
    (dir, config)
}

/// One evaluation episode (seed 0, acting `mean`) of the committed policy in `run` on `track`.
pub fn evaluate_seed0(run: &Path, track: &str) -> EpisodeMetrics {
    let track = Arc::new(Track::load(track).unwrap());
    let (mut agent, _) = dreamer_agent::checkpoint::load_for_acting(run, track.clone()).unwrap();
    agent.set_eval_action(EvalAction::Mean);
    let mut protocol = dreamer_agent::train::eval_protocol(&agent.config);
    protocol.episodes = 1;
    let mut env = protocol.env(track, &agent.config.env).unwrap();
    let result = protocol.run_in_mode(&mut env, &mut agent).unwrap();
    result.episodes[0].clone()
}

/// Training options for the tiny `debug` preset on Austria, seed 3, with `sets` overrides.
pub fn debug_options(out: PathBuf, sets: &[&str]) -> dreamer_agent::train::TrainOptions {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    dreamer_agent::train::TrainOptions {
        config: DreamerConfig::load("debug", &sets).expect("debug preset"),
        track: austria(),
        seed: 3,
        out,
        resume: false,
        steps: None,
        stop_after: None,
    }
}

/// `(step, progress)` of every evaluation in the run directory `dir`.
pub fn evals(dir: &Path) -> Vec<(u64, f32)> {
    eval::RunDir::open(dir)
        .unwrap()
        .read_eval()
        .unwrap()
        .records
        .iter()
        .map(|r| (r.step, r.progress))
        .collect()
}

/// `(step, updates, losses, training-episode stats)` of one training round.
type RoundLosses = (u64, u64, Vec<(String, f32)>, String);

/// A `debug` run (with `extra` overrides) stopped at 1000 agent steps and resumed logs exactly
/// the metrics and evaluations of the same run uninterrupted.
pub fn assert_resume_matches_uninterrupted(tag: &str, extra: &[&str]) {
    use dreamer_agent::train::{MetricsRecord, Silent, Trainer};
    use eval::RunDir;
    let (a, b) = (
        scratch("dreamer-test", &format!("{tag}-a")),
        scratch("dreamer-test", &format!("{tag}-b")),
    );
    let mut sets = vec!["train.steps=1700", "schedule.eval_every=300"];
    sets.extend(extra);
    Trainer::new(&debug_options(a.clone(), &sets))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap();
    let finished = Trainer::new(&debug_options(b.clone(), &sets))
        .unwrap()
        .run(Some(1000), &mut Silent)
        .unwrap();
    assert!(!finished);
    assert!(!RunDir::open(&b).unwrap().is_done());
    let mut resumed = debug_options(b.clone(), &[]);
    resumed.resume = true;
    assert!(Trainer::new(&resumed)
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());

    let (ra, rb) = (RunDir::open(&a).unwrap(), RunDir::open(&b).unwrap());
    let strip = |run: &RunDir| -> Vec<RoundLosses> {
        run.read_metrics::<MetricsRecord>()
            .unwrap()
            .records
            .into_iter()
            .map(|r| {
                let episodes = serde_json::to_string(&r.episodes).unwrap();
                (
                    r.step,
                    r.train_steps,
                    r.loss.into_iter().collect(),
                    episodes,
                )
            })
            .collect()
    };
    let (ma, mb) = (strip(&ra), strip(&rb));
    assert!(ma.len() > 5);
    assert_eq!(ma, mb);
    let evals = |run: &RunDir| evals(run.path());
    assert!(evals(&ra).len() >= 3);
    assert_eq!(evals(&ra), evals(&rb));
    // The second evaluation mode's log is cut and rewritten on resume too.
    let other = |run: &RunDir| std::fs::read_to_string(run.path().join("eval_mean.jsonl")).unwrap();
    assert_eq!(other(&ra).lines().count(), evals(&ra).len());
    assert_eq!(other(&ra), other(&rb));
    // The last checkpoints are the same bytes: weights, the three optimisers' moments and steps.
    let last_weights = |run: &RunDir| {
        let last = dreamer_agent::checkpoint::list(&run.checkpoints_dir()).unwrap();
        std::fs::read(last.last().unwrap().join("weights.safetensors")).unwrap()
    };
    assert!(last_weights(&ra) == last_weights(&rb), "weights differ");
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The metrics of a whole `debug` run of 2,400 agent steps with 20 updates a round and no
/// evaluation (`extra` overrides on top), after checking that it logged at least 10 rounds, every
/// loss finite. The run directory is removed.
pub fn tiny_run_metrics(tag: &str, extra: &[&str]) -> Vec<dreamer_agent::train::MetricsRecord> {
    use dreamer_agent::train::{MetricsRecord, Silent, Trainer};
    let out = scratch("dreamer-test", tag);
    let mut sets = extra.to_vec();
    sets.extend([
        "train.steps=2400",
        "train.train_steps=20",
        "schedule.eval_every=100000",
    ]);
    let mut trainer = Trainer::new(&debug_options(out.clone(), &sets)).unwrap();
    assert!(trainer.run(None, &mut Silent).unwrap());
    let metrics = eval::RunDir::open(&out)
        .unwrap()
        .read_metrics::<MetricsRecord>()
        .unwrap()
        .records;
    assert!(metrics.len() >= 10, "{} rounds", metrics.len());
    assert!(metrics
        .iter()
        .all(|r| r.loss.values().all(|v| v.is_finite())));
    let _ = std::fs::remove_dir_all(&out);
    metrics
}
