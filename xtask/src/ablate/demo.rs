//! `cargo xtask ablate --demo`: run directories of **made-up** records for the selected runs, so
//! that the report's tables and plots can be shown without training (the layout figure in
//! `docs/eval.md` is drawn this way).
//!
//! Each run gets a reward-loss curve (an exponential decay with noise and one or two spikes) and
//! an evaluation curve (a saturating rise with noise) over the budget, seeded by the run's name,
//! so the same command draws the same figure. Every directory holds the `SYNTHETIC` marker
//! ([`eval::RunDir::mark_synthetic`]), so the report lists them as made up and every plot they
//! enter is titled "SYNTHETIC DATA". A run directory that already exists is never written into.

use std::path::Path;

use anyhow::bail;
use eval::{EpisodeMetrics, EvalRecord, RunDir};

use super::grid::Run;

/// What the `SYNTHETIC` marker of a demo run says.
pub const ORIGIN: &str =
    "cargo xtask ablate --demo: made-up curves seeded by the run's name; no training ran";

/// Budget (env steps) of a demo run when `--budget` is not given.
pub const DEFAULT_BUDGET: u64 = 300_000;

/// Training rounds logged per demo run.
const ROUNDS: u64 = 100;

/// Evaluations per demo run.
const EVALUATIONS: u64 = 20;

/// Episodes per made-up evaluation.
const EPISODES: u64 = 5;

/// A made-up evaluation episode: `progress` laps, crashed unless `clean`.
fn made_up_episode(seed: u64, progress: f64, clean: bool) -> EpisodeMetrics {
    EpisodeMetrics {
        seed,
        progress: progress as f32,
        laps: progress.floor() as u32,
        lap_times: Vec::new(),
        collision: !clean,
        mean_speed: 2.0,
        time: 40.0,
        steps: 1333,
        total_reward: progress as f32,
    }
}

/// SplitMix64: enough randomness for made-up curves, seeded per run.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[-1, 1)`.
    fn symmetric(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// FNV-1a of the run's name: the seed of its curves.
fn seed_of(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Where the made-up progress curve of `run` levels off (laps): the variants differ so that the
/// plot's lines can be told apart, nothing more.
fn plateau(run: &Run) -> f64 {
    let input = match run.input {
        "lidar" => 1.0,
        "lidaroccupancy" => 1.15,
        _ => 1.3,
    };
    let cell = if run.cell == "ls3c" { 0.05 } else { 0.0 };
    let divergence = match run.divergence {
        "hellinger" => -0.05,
        "dcd" => 0.05,
        _ => 0.0,
    };
    input + cell + divergence
}

/// Writes the made-up run directories of `runs` under `out` (see the module docs).
///
/// # Errors
/// When a run's directory exists already (nothing is overwritten), or on I/O errors.
pub fn write_runs(out: &Path, runs: &[Run], budget: u64) -> anyhow::Result<()> {
    let budget = budget.max(ROUNDS);
    if let Some(r) = runs.iter().find(|r| out.join(r.name()).exists()) {
        bail!(
            "{} exists; --demo writes made-up runs only into new directories (use another --out)",
            out.join(r.name()).display()
        );
    }
    for run in runs {
        let mut rng = SplitMix(seed_of(&run.name()));
        let config = format!("# {ORIGIN}\nseed = {}\n", run.seed);
        let dir = RunDir::create(out.join(run.name()), &config)?;
        dir.mark_synthetic(&format!("{ORIGIN}\n"))?;
        let spikes: Vec<u64> = (0..1 + rng.next() % 2)
            .map(|_| 20 + rng.next() % (ROUNDS - 20))
            .collect();
        for k in 1..=ROUNDS {
            let step = k * budget / ROUNDS;
            let x = step as f64 / budget as f64;
            let mut reward = 0.93 + 1.35 * (-x / 0.12).exp() + 0.01 * rng.symmetric();
            if spikes.contains(&k) {
                reward *= 2.3;
            }
            dir.append_metrics(&serde_json::json!({
                "step": step,
                "train_steps": 10 * k,
                "wall_s": step as f64 / 12.0,
                "loss": { "reward": reward },
                "time": { "train_s": 10.0 * (0.3 + 0.02 * rng.symmetric()) },
            }))?;
        }
        let top = plateau(run);
        for k in 1..=EVALUATIONS {
            let step = k * budget / EVALUATIONS;
            let x = step as f64 / budget as f64;
            let progress = (top * (1.0 - (-x / 0.3).exp()) + 0.08 * rng.symmetric()).max(0.0);
            // Crashes grow rarer as the made-up driver improves.
            let episodes = (0..EPISODES)
                .map(|seed| made_up_episode(seed, progress, 0.5 * rng.symmetric() + x > 0.6))
                .collect();
            dir.append_eval(&EvalRecord {
                step,
                progress: progress as f32,
                episodes,
            })?;
        }
        dir.mark_done(&format!("{ORIGIN}\n"))?;
    }
    Ok(())
}
