//! Every knob of a model-free run in one TOML file: `algo`, `[env]`, `[obs]`, `[action]`,
//! `[run]` and one table per algorithm.
//!
//! The defaults are the reference hyperparameters (`docs/reference/algorithms.md` §7-10). The
//! presets in `experiments/configs/model-free/` (`ppo`, `sac`, `d4pg`, `mpo`, `mbpo`) are
//! overlays on them that choose the algorithm and list only what they change. A file and its `--set`
//! overrides are merged as TOML first and read once, so an unknown key anywhere is an error that
//! names it. A run's resolved `config.toml` spells out every value.

use eval::config_text::non_finite_key;
use racing_sim::EnvParams;
use serde::{Deserialize, Serialize};

use crate::hyperparams::{D4pgParams, MpoParams, PpoParams, SacParams};
use crate::mbpo::MbpoParams;
use crate::obs::ObsParams;
use crate::MfError;

/// The presets shipped in `experiments/configs/model-free/`, embedded so the binary works
/// anywhere.
pub const PRESETS: [(&str, &str); 5] = [
    (
        "ppo",
        include_str!("../../../experiments/configs/model-free/ppo.toml"),
    ),
    (
        "sac",
        include_str!("../../../experiments/configs/model-free/sac.toml"),
    ),
    (
        "d4pg",
        include_str!("../../../experiments/configs/model-free/d4pg.toml"),
    ),
    (
        "mpo",
        include_str!("../../../experiments/configs/model-free/mpo.toml"),
    ),
    (
        "mbpo",
        include_str!("../../../experiments/configs/model-free/mbpo.toml"),
    ),
];

/// The learning algorithm.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Proximal policy optimisation (Schulman et al. 2017), on-policy.
    #[default]
    Ppo,
    /// Soft actor-critic (Haarnoja et al. 2018), off-policy.
    Sac,
    /// Distributed distributional DDPG (Barth-Maron et al. 2018), off-policy.
    D4pg,
    /// Maximum a posteriori policy optimisation (Abdolmaleki et al. 2018), off-policy.
    Mpo,
    /// Model-based policy optimisation (Janner et al. 2019): SAC on model rollouts.
    Mbpo,
}

impl Algo {
    /// The name used in configs, tables and run names (`ppo`, …).
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ppo => "ppo",
            Algo::Sac => "sac",
            Algo::D4pg => "d4pg",
            Algo::Mpo => "mpo",
            Algo::Mbpo => "mbpo",
        }
    }
}

/// How actions reach the car.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionParams {
    /// The learner's motor output in `[-1, 1]` is mapped linearly onto this range of the
    /// simulator's motor command, as for the Dreamer agents (`model.motor_range`). Default
    /// `[0.005, 1.0]` (racing_dreamer's).
    pub motor_range: [f32; 2],
}

impl Default for ActionParams {
    fn default() -> Self {
        Self {
            motor_range: [0.005, 1.0],
        }
    }
}

impl ActionParams {
    /// The simulator's action for a learner's action (clipped into `[-1, 1]` first).
    pub fn to_env(&self, a: [f32; 2]) -> [f32; 2] {
        let [lo, hi] = self.motor_range;
        let motor = a[0].clamp(-1.0, 1.0);
        [lo + (motor + 1.0) * 0.5 * (hi - lo), a[1].clamp(-1.0, 1.0)]
    }
}

/// The run's schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunParams {
    /// Agent steps of the whole run, summed over the environments. Default 1,000,000.
    pub steps: u64,
    /// Environments stepped in parallel (racing_sim::VecEnv). Default 8.
    pub envs: usize,
    /// Simulator threads (0 = all cores). Default 0.
    pub threads: usize,
    /// Agent steps between evaluations (the paper's protocol). Default 20,000.
    pub eval_every: u64,
    /// Episodes per evaluation. Default 5.
    pub eval_episodes: usize,
    /// Agent steps between checkpoints. At a checkpoint every environment starts a new episode,
    /// in a resumed run as in one that never stopped, so that resuming is exact. Default 100,000.
    pub checkpoint_every: u64,
    /// Checkpoints kept (the newest ones). Default 2.
    pub keep_checkpoints: usize,
    /// Agent steps between two lines of `metrics.jsonl`. Default 5,000.
    pub log_every: u64,
}

impl Default for RunParams {
    fn default() -> Self {
        Self {
            steps: 1_000_000,
            envs: 8,
            threads: 0,
            eval_every: 20_000,
            eval_episodes: 5,
            checkpoint_every: 100_000,
            keep_checkpoints: 2,
            log_every: 5_000,
        }
    }
}

/// A whole model-free run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MfConfig {
    /// Which learner.
    pub algo: Algo,
    /// The simulator (racing-sim's [`EnvParams`]).
    pub env: EnvParams,
    /// The input vector.
    pub obs: ObsParams,
    /// The action mapping.
    pub action: ActionParams,
    /// The schedule.
    pub run: RunParams,
    /// PPO's hyperparameters.
    pub ppo: PpoParams,
    /// SAC's hyperparameters.
    pub sac: SacParams,
    /// D4PG's hyperparameters.
    pub d4pg: D4pgParams,
    /// MPO's hyperparameters.
    pub mpo: MpoParams,
    /// MBPO's hyperparameters (its SAC's are `sac`).
    pub mbpo: MbpoParams,
}

impl MfConfig {
    /// A preset by name (`ppo`, `sac`, `d4pg`, `mpo`, `mbpo`) or a TOML file by path, with
    /// `overrides` (`section.key=value`, the value in TOML syntax; a bare word is read as a
    /// string).
    ///
    /// # Errors
    /// [`MfError::Config`] naming the file, the unknown preset, the malformed override or the
    /// unknown/invalid key.
    pub fn load(source: &str, overrides: &[String]) -> Result<Self, MfError> {
        Self::load_stack(&[source.to_string()], overrides)
    }

    /// Presets or files applied in order, each after the sources its `base` key names
    /// ([`run::preset`]), then `overrides`.
    ///
    /// # Errors
    /// As [`MfConfig::load`].
    pub fn load_stack(sources: &[String], overrides: &[String]) -> Result<Self, MfError> {
        let resolved = run::preset::resolve(&PRESETS, sources, overrides)?;
        Self::from_table(resolved.table, &resolved.origin)
    }

    /// Parses `text` (from `origin`, for messages; its `base` sources applied beneath it) and
    /// applies `overrides`.
    ///
    /// # Errors
    /// As [`MfConfig::load`].
    pub fn from_toml(text: &str, origin: &str, overrides: &[String]) -> Result<Self, MfError> {
        let mut table = run::preset::resolve_text(&PRESETS, text, origin, None)?;
        run::preset::apply_overrides(&mut table, overrides)?;
        let origin = if overrides.is_empty() {
            origin.to_string()
        } else {
            format!("{origin} with --set {}", overrides.join(" "))
        };
        Self::from_table(table, &origin)
    }

    fn from_table(table: toml::Table, origin: &str) -> Result<Self, MfError> {
        if let Some(key) = non_finite_key(&table, "") {
            return Err(MfError::Config(format!(
                "{origin}: {key}: must be a finite number"
            )));
        }
        let config: MfConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| MfError::Config(format!("{origin}: {e}")))?;
        config
            .validate()
            .map_err(|e| MfError::Config(format!("{origin}: {e}")))?;
        Ok(config)
    }

    /// Reads a resolved config (a run's or a checkpoint's `config.toml`): keys added to `[env]`
    /// after the file was written take the values the run had
    /// ([`racing_sim::legacy::upgrade_resolved_env`]).
    ///
    /// # Errors
    /// As [`MfConfig::load`].
    pub fn from_resolved_toml(text: &str, origin: &str) -> Result<Self, MfError> {
        let mut table: toml::Table = text
            .parse()
            .map_err(|e| MfError::Config(format!("{origin}: {e}")))?;
        racing_sim::legacy::upgrade_resolved_env(&mut table);
        let text = toml::to_string(&table).expect("a parsed table serialises");
        Self::from_toml(&text, origin, &[])
    }

    /// The resolved config as TOML (a run's `config.toml`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The offending key and why, as a message.
    pub fn validate(&self) -> Result<(), String> {
        self.env.validate().map_err(|e| format!("env: {e}"))?;
        let r = &self.run;
        for (key, v) in [
            ("run.envs", r.envs as u64),
            ("run.eval_every", r.eval_every),
            ("run.eval_episodes", r.eval_episodes as u64),
            ("run.checkpoint_every", r.checkpoint_every),
            ("run.keep_checkpoints", r.keep_checkpoints as u64),
            ("run.log_every", r.log_every),
        ] {
            if v == 0 {
                return Err(format!("{key}: must be at least 1"));
            }
        }
        let [lo, hi] = self.action.motor_range;
        if !(-1.0 <= lo && lo < hi && hi <= 1.0) {
            return Err("action.motor_range: must be [lo, hi] with -1 <= lo < hi <= 1".into());
        }
        if self.obs.clip.is_nan() || self.obs.clip <= 0.0 {
            return Err("obs.clip: must be positive".into());
        }
        match self.algo {
            Algo::Ppo => self.ppo.validate(),
            Algo::Sac => self.sac.validate(),
            Algo::D4pg => self.d4pg.validate(),
            Algo::Mpo => self.mpo.validate(),
            Algo::Mbpo if self.obs.normalize => Err(
                "obs.normalize: must be false for mbpo (its crash test reads ranges from the raw \
                 input)"
                    .into(),
            ),
            Algo::Mbpo => self.sac.validate().and_then(|()| self.mbpo.validate()),
        }
    }
}

/// Checks that each `(key, value)` is a positive finite number.
pub(crate) fn positive(pairs: &[(&str, f32)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((key, v)) => Err(format!("{key}: must be a positive number, got {v}")),
        None => Ok(()),
    }
}

/// Checks that each `(key, value)` lies in `[0, 1]`.
pub(crate) fn unit_interval(pairs: &[(&str, f32)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        Some((key, v)) => Err(format!("{key}: must be in [0, 1], got {v}")),
        None => Ok(()),
    }
}

/// Checks that each `(key, value)` is at least 1.
pub(crate) fn at_least_one(pairs: &[(&str, usize)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| *v == 0) {
        Some((key, _)) => Err(format!("{key}: must be at least 1")),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_loads_and_names_its_algorithm() {
        for (name, _) in PRESETS {
            let c = MfConfig::load(name, &[]).unwrap();
            assert_eq!(c.algo.name(), name);
            let back = MfConfig::from_toml(&c.to_toml(), "resolved", &[]).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn a_resolved_config_from_before_the_calibration_reads_as_the_first_simulator() {
        // A committed record's config.toml: every [env] value of its day, none of the keys added
        // with the racecar_gym car.
        let old = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../experiments/results/model-free/ppo-austria-s0/config.toml"
        ))
        .unwrap();
        assert!(!old.contains("preset") && !old.contains("walls"));
        let c = MfConfig::from_resolved_toml(&old, "ppo-austria-s0").unwrap();
        assert_eq!(
            c.env.vehicle,
            racing_sim::vehicle::VehiclePreset::F1tenthGym.params()
        );
        assert_eq!(c.env.walls, racing_sim::track::WallSource::Raster);
        // Read as a new config, the same file would be the calibrated simulator.
        let fresh = MfConfig::from_toml(&old, "as new", &[]).unwrap();
        assert_eq!(fresh.env.walls, racing_sim::track::WallSource::Mesh);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = MfConfig::load("ppo", &["ppo.lrr=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lrr"), "{e}");
        let e = MfConfig::load("ppo", &["ppo.lr=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("ppo.lr"), "{e}");
        let e = MfConfig::load("ppo", &["ppo.lr=nan".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("ppo.lr") && e.contains("finite"), "{e}");
        let e = MfConfig::load("nope", &[]).unwrap_err().to_string();
        assert!(e.contains("neither a preset"), "{e}");
        let e = MfConfig::load("ppo", &["algo=dqn".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("dqn"), "{e}");
    }

    #[test]
    fn the_motor_maps_onto_its_range_and_steering_is_clipped() {
        let a = ActionParams::default();
        assert_eq!(a.to_env([-1.0, 2.0]), [0.005, 1.0]);
        assert_eq!(a.to_env([1.0, -0.5]), [1.0, -0.5]);
    }
}
