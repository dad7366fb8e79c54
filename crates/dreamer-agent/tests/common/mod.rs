//! Pieces the integration tests share: scratch directories, the Austria track, and replaying a
//! committed policy's recorded evaluation episode.

#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::sync::Arc;

use dreamer_agent::{Agent, DreamerConfig, EvalAction};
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
    let ckpt = dreamer_agent::checkpoint::resolve(run).unwrap();
    let config = dreamer_agent::checkpoint::config(&ckpt).unwrap();
    let mut agent = Agent::new(&config, track.clone(), 0).unwrap();
    dreamer_agent::checkpoint::load_weights(&ckpt, &mut agent, false).unwrap();
    agent.set_eval_action(EvalAction::Mean);
    let mut protocol = dreamer_agent::train::eval_protocol(&agent.config);
    protocol.episodes = 1;
    let mut env = protocol.env(track, &agent.config.env).unwrap();
    let result = protocol.run_in_mode(&mut env, &mut agent).unwrap();
    result.episodes[0].clone()
}
