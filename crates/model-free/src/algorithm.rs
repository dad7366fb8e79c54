//! What every learner offers the run loop: acting on a batch of inputs, one iteration of
//! collecting and learning, and its state in a checkpoint folder.

use std::collections::BTreeMap;
use std::path::Path;

use eval::ActMode;
use nn::Tensor;

use crate::collect::Collector;
use crate::config::{Algo, MfConfig};
use crate::MfError;

/// Named scalars of an iteration (losses, statistics), written to `metrics.jsonl`.
pub type Metrics = BTreeMap<String, f64>;

/// A model-free learner. Its parameters and named optimisers ([`run::Learner`]) are what its
/// checkpoint's `weights.safetensors` holds.
pub trait Algorithm: run::Learner {
    /// Actions in `[-1, 1]²` (before clipping) for inputs `obs: [n, d]`: sampled with the
    /// learner's exploration in [`ActMode::Sample`], the most likely in [`ActMode::Mode`].
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]>;

    /// One iteration: gathers experience with `collector` and learns from it.
    ///
    /// # Errors
    /// [`MfError::Diverged`] naming the term that became non-finite, or the collector's errors.
    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError>;

    /// Writes the learner's state (weights, optimisers, generators, replay) into `dir`.
    ///
    /// # Errors
    /// I/O errors naming the file.
    fn save(&self, dir: &Path) -> Result<(), MfError>;

    /// Reads the state [`Algorithm::save`] wrote, all of it (what resuming needs; acting reads
    /// only [`Algorithm::acting_groups`], see [`crate::checkpoint::load_acting`]).
    ///
    /// # Errors
    /// [`MfError::Checkpoint`] or I/O errors naming the file.
    fn load(&mut self, dir: &Path) -> Result<(), MfError>;

    /// The parameter groups [`Algorithm::act`] reads, by the first component of their names
    /// (`"actor"` is every `actor/…`): what an exported policy holds. Critics, target networks,
    /// temperatures and dual variables only train, and make up most of a checkpoint's weights.
    fn acting_groups(&self) -> &'static [&'static str];

    /// Called after every environment was reset (at a checkpoint): drop pending partial
    /// transitions.
    fn on_reset(&mut self) {}
}

/// The learner `config.algo` for `dim`-long inputs and `envs` environments, seeded by `seed`.
///
/// # Errors
/// [`MfError::Config`] for sizes the learner cannot use.
pub fn build(config: &MfConfig, dim: usize, seed: u64) -> Result<Box<dyn Algorithm>, MfError> {
    let envs = config.run.envs;
    Ok(match config.algo {
        Algo::Ppo => Box::new(crate::ppo::Ppo::new(
            &config.ppo,
            dim,
            envs,
            config.run.steps,
            seed,
        )),
        Algo::Sac => Box::new(crate::sac::Sac::new(&config.sac, dim, envs, seed)),
        Algo::D4pg => Box::new(crate::d4pg::D4pg::new(&config.d4pg, dim, envs, seed)),
        Algo::Mpo => Box::new(crate::mpo::Mpo::new(&config.mpo, dim, envs, seed)),
        Algo::Mbpo => Box::new(crate::mbpo::Mbpo::new(
            &config.mbpo,
            &config.sac,
            (dim, config.env.lidar.range_max),
            envs,
            seed,
        )),
    })
}

/// `metrics` unchanged when every value is finite, else [`MfError::Diverged`] naming the first
/// non-finite one and `algo`.
///
/// # Errors
/// As described.
pub fn check_finite(algo: &str, metrics: Metrics) -> Result<Metrics, MfError> {
    match metrics.iter().find(|(_, v)| !v.is_finite()) {
        Some((k, v)) => Err(MfError::Diverged(format!("{algo}: `{k}` is {v}"))),
        None => Ok(metrics),
    }
}

/// Means of the values of several updates' metrics, key by key, each over the updates that
/// report it (an iteration before learning starts reports nothing; an actor updated every other
/// step reports its terms half as often).
pub fn mean_metrics(all: &[Metrics]) -> Metrics {
    let mut sum: BTreeMap<String, (f64, u32)> = BTreeMap::new();
    for m in all {
        for (k, v) in m {
            let e = sum.entry(k.clone()).or_insert((0.0, 0));
            e.0 += v;
            e.1 += 1;
        }
    }
    sum.into_iter()
        .map(|(k, (s, n))| (k, s / f64::from(n)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_metric_is_averaged_over_the_updates_that_report_it() {
        let a = Metrics::from([("q".to_string(), 1.0), ("pi".to_string(), 4.0)]);
        let b = Metrics::from([("q".to_string(), 3.0)]);
        let m = mean_metrics(&[a, b, Metrics::new()]);
        assert_eq!(m["q"], 2.0);
        assert_eq!(m["pi"], 4.0);
    }
}
