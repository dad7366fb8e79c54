//! The learned rows of Table 5 from committed training records: the run directories (config.toml,
//! invocations.jsonl, eval.jsonl) that `dreamer train` wrote under `experiments/results/dreamer/`,
//! matched to a method by their encoder, cell and divergence, and those that `model-free train`
//! wrote under `experiments/results/model-free/`, matched by their `algo` (see [`Family`]).
//!
//! Steps are converted to the paper's unit, simulator steps of 0.01 s (racing_dreamer counts 4
//! per agent step at its action repeat 4; this simulator's default agent step is 3 of them), with
//! each run's own `env.action_repeat` and `env.physics_dt`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use eval::{CurvePoint, RunDir};
use serde::Deserialize;

use crate::figure7::FROM_ABLATE;

mod provenance;
pub use provenance::provenance_of;

/// The paper's simulator step (s).
const PAPER_SIM_STEP_S: f64 = 0.01;

/// One run's evaluation curve, for one method and track.
pub struct RecordCurve {
    /// The Table 5 method.
    pub method: &'static str,
    /// The family of the binary that wrote it.
    pub family: Family,
    /// The track's name.
    pub track: String,
    /// The run directory.
    pub dir: PathBuf,
    /// Evaluations, steps in simulator steps of 0.01 s.
    pub curve: Vec<CurvePoint>,
    /// When the run was started (its first invocation), seconds since the Unix epoch.
    pub started: u64,
    /// Its seed.
    pub seed: u64,
    /// Its `config.toml` text.
    pub config: String,
}

/// The fields of an `invocations.jsonl` line that both binaries write.
#[derive(Deserialize)]
struct Invocation {
    track: String,
    seed: u64,
    /// When it ran: `dreamer train` writes it here...
    #[serde(default)]
    unix_time: u64,
    /// ...and `model-free train` in its provenance.
    #[serde(default)]
    provenance: Option<InvocationTime>,
}

#[derive(Deserialize)]
struct InvocationTime {
    #[serde(default)]
    unix_time: u64,
}

impl Invocation {
    /// Seconds since the Unix epoch when it ran (0 when the line does not say).
    fn unix_time(&self) -> u64 {
        self.provenance
            .as_ref()
            .map_or(self.unix_time, |p| p.unix_time)
    }
}

/// The car and walls of the run in `dir`, from its resolved `config.toml` (keys it lacks take the
/// first simulator's values, as `eval` reads them): e.g. `racecar_gym, mesh` or
/// `f1tenth_gym, raster`; `?` when the file cannot be read.
pub fn simulator_of(dir: &std::path::Path) -> String {
    let Some(mut table) = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
    else {
        return "?".into();
    };
    racing_sim::legacy::upgrade_resolved_env(&mut table);
    let env = table.get("env").and_then(|e| e.as_table());
    let preset = env
        .and_then(|e| e.get("vehicle"))
        .and_then(|v| v.get("preset"))
        .and_then(|p| p.as_str());
    let walls = env.and_then(|e| e.get("walls")).and_then(|w| w.as_str());
    format!("{}, {}", preset.unwrap_or("?"), walls.unwrap_or("?"))
}

/// Simulator steps of 0.01 s per agent step of the run whose resolved `config.toml` is `table`:
/// `env.action_repeat · env.physics_dt / 0.01`, with the simulator's defaults for keys it lacks.
pub fn sim_steps_per_agent_step(table: &toml::Table) -> f64 {
    let defaults = racing_sim::EnvParams::default();
    let env = table.get("env").and_then(|e| e.as_table());
    let get = |key: &str| env.and_then(|e| e.get(key));
    let repeat = get("action_repeat")
        .and_then(|v| v.as_integer())
        .map_or(f64::from(defaults.action_repeat), |v| v as f64);
    let dt = get("physics_dt")
        .and_then(|v| v.as_float())
        .unwrap_or(f64::from(defaults.physics_dt));
    repeat * dt / PAPER_SIM_STEP_S
}

/// `curve` with agent steps turned into simulator steps of 0.01 s.
pub fn to_sim_steps(curve: Vec<CurvePoint>, sim_per_agent: f64) -> Vec<CurvePoint> {
    curve
        .into_iter()
        .map(|p| CurvePoint {
            step: (p.step as f64 * sim_per_agent).round() as u64,
            ..p
        })
        .collect()
}

/// The model-free methods of Table 5, built by the `model-free` crate: each is both the Table 5
/// method name and the `algo` of its runs' `config.toml` (`model-free train --config <algo>`).
pub const MODEL_FREE: [&str; 4] = ["d4pg", "mpo", "ppo", "sac"];

/// DreamerV2's rows of Table 5: categorical latents, GRU, KL (balanced), per `model.obs`.
pub const DREAMERV2: [&str; 2] = ["dreamerv2+lidar", "dreamerv2+lidaroccupancy"];

/// DreamerV3's rows of Table 5: DreamerV2's latents with two-hot critics and percentile return
/// normalisation, per `model.obs`.
pub const DREAMERV3: [&str; 2] = ["dreamerv3+lidar", "dreamerv3+lidaroccupancy"];

/// Which binary's training records a directory holds, and so how a run's resolved config names
/// its Table 5 method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// `dreamer train` runs: the [`FROM_ABLATE`] method of the config's `model.obs`, `rssm.cell`
    /// and `rssm.divergence` for Gaussian latents; for categorical ones a [`DREAMERV3`] row with
    /// `heads.value = "two_hot"` and `train.return_norm = "percentile"`, a [`DREAMERV2`] row with
    /// neither, and none for a mixture.
    Dreamer,
    /// `model-free train` runs: the config's top-level `algo`, one of [`MODEL_FREE`].
    ModelFree,
    /// `pilco train` runs: a resolved config with PILCO's `[state]`, `[cost]` and `[learn]`
    /// tables is the `pilco` row.
    ModelBased,
}

impl Family {
    /// The method a resolved config of this family trains, if it is one of the table's.
    fn method_of(self, config: &toml::Table) -> Option<&'static str> {
        match self {
            Family::Dreamer => {
                let key = |section: &str, key: &str| {
                    config.get(section)?.get(key)?.as_str().map(str::to_string)
                };
                // Configs resolved before the latent was a key are Gaussian (DreamerV1).
                let latent = key("rssm", "latent").unwrap_or_else(|| "gaussian".into());
                if latent == "categorical" {
                    let obs = (key("rssm", "cell")? == "gru" && key("rssm", "divergence")? == "kl")
                        .then(|| key("model", "obs"))??;
                    // Resolved before these were keys: DreamerV2's choices.
                    let two_hot = key("heads", "value").is_some_and(|v| v == "two_hot");
                    let normed = key("train", "return_norm").is_some_and(|v| v == "percentile");
                    let rows = match (two_hot, normed) {
                        (false, false) => DREAMERV2,
                        (true, true) => DREAMERV3,
                        _ => return None,
                    };
                    return rows
                        .iter()
                        .copied()
                        .find(|m| m.ends_with(&format!("+{obs}")));
                }
                let prefix = format!(
                    "{}-{}-{}",
                    key("model", "obs")?,
                    key("rssm", "cell")?,
                    key("rssm", "divergence")?
                );
                FROM_ABLATE
                    .iter()
                    .find(|(_, p)| *p == prefix)
                    .map(|(m, _)| *m)
            }
            Family::ModelFree => {
                let algo = config.get("algo")?.as_str()?;
                MODEL_FREE.iter().copied().find(|m| *m == algo)
            }
            Family::ModelBased => ["state", "cost", "learn"]
                .iter()
                .all(|t| config.get(*t).is_some_and(toml::Value::is_table))
                .then_some("pilco"),
        }
    }
}

/// For each method and track of `tracks`, the newest seed-0 run of `family` directly under
/// `root` (none where there is none). Directories that are not runs of one of the family's
/// methods are skipped; a run directory that cannot be read is an error naming it.
pub fn newest_seed0(
    root: &Path,
    tracks: &[String],
    family: Family,
) -> anyhow::Result<Vec<RecordCurve>> {
    let mut found: Vec<RecordCurve> = Vec::new();
    for record in runs_under(root, tracks, family)? {
        if record.seed == 0 {
            keep_newest(&mut found, record);
        }
    }
    Ok(found)
}

/// The other seeds of the run `seed0` (a [`newest_seed0`] record): the runs of its family beside
/// it (in its parent directory) with its method and track, a seed other than 0 and a
/// `config.toml` identical to its own (the seed is not part of a resolved config, so an identical
/// one is the same configuration), the newest per seed, in seed order.
pub fn other_seeds(seed0: &RecordCurve) -> anyhow::Result<Vec<RecordCurve>> {
    let Some(root) = seed0.dir.parent() else {
        return Ok(Vec::new());
    };
    let mut found: Vec<RecordCurve> = Vec::new();
    for record in runs_under(root, std::slice::from_ref(&seed0.track), seed0.family)? {
        if record.seed == 0 || record.method != seed0.method || record.config != seed0.config {
            continue;
        }
        match found.iter_mut().find(|r| r.seed == record.seed) {
            Some(older) if older.started < record.started => *older = record,
            Some(_) => {}
            None => found.push(record),
        }
    }
    found.sort_by_key(|r| r.seed);
    Ok(found)
}

/// Every run of `family` on one of `tracks` directly under `root`, in directory-name order.
fn runs_under(root: &Path, tracks: &[String], family: Family) -> anyhow::Result<Vec<RecordCurve>> {
    let mut found: Vec<RecordCurve> = Vec::new();
    let Ok(entries) = std::fs::read_dir(root) else {
        return Ok(found);
    };
    let mut dirs: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    dirs.sort();
    for dir in dirs {
        let (config_path, invocations) = (dir.join("config.toml"), dir.join("invocations.jsonl"));
        if !config_path.is_file() || !invocations.is_file() || !dir.join("eval.jsonl").is_file() {
            continue;
        }
        let reading = || format!("reading {}", dir.display());
        let text = std::fs::read_to_string(&config_path).with_context(reading)?;
        let config: toml::Table = text
            .parse()
            .with_context(|| format!("{}: not TOML", config_path.display()))?;
        let Some(method) = family.method_of(&config) else {
            continue;
        };
        let first: Invocation = eval::read_jsonl(&invocations)
            .with_context(reading)?
            .records
            .into_iter()
            .next()
            .with_context(|| format!("{} is empty", invocations.display()))?;
        if !tracks.contains(&first.track) {
            continue;
        }
        let sim_per_agent = sim_steps_per_agent_step(&config);
        let curve = RunDir::open(&dir)
            .and_then(|rd| rd.eval_curve())
            .with_context(reading)?;
        let started = first.unix_time();
        found.push(RecordCurve {
            method,
            family,
            track: first.track,
            seed: first.seed,
            dir,
            curve: to_sim_steps(curve, sim_per_agent),
            started,
            config: text,
        });
    }
    Ok(found)
}

/// Adds `record` to `found` unless `found` has a newer run of its method and track, which it
/// replaces otherwise.
pub fn keep_newest(found: &mut Vec<RecordCurve>, record: RecordCurve) {
    match found
        .iter_mut()
        .find(|r| r.method == record.method && r.track == record.track)
    {
        Some(older) if older.started < record.started => *older = record,
        Some(_) => {}
        None => found.push(record),
    }
}

#[cfg(test)]
mod test;
