//! The run's configuration: the simulator, the centreline state, the cost, the learning loop and
//! the schedule, read from stacked presets (`run::preset`) with `--set` overrides. Every
//! adaptation of PILCO to the racing task is one key here.

use racing_sim::EnvParams;
use serde::{Deserialize, Serialize};

use crate::error::{PilcoRacingError, Result};

/// The shipped presets: `pilco` (experiments/configs/pilco.toml).
pub const PRESETS: [run::preset::Preset; 1] = [(
    "pilco",
    include_str!("../../../experiments/configs/pilco.toml"),
)];

/// The centreline state (see [`crate::state`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StateParams {
    /// Arc length (m) ahead of the car's projection at which the curvature input is read: the
    /// policy sees the corner before it is in it. Default 1.0.
    pub lookahead_m: f32,
    /// Smallest standard deviation a state is standardised by, in its own units: a state that
    /// barely varied in the random episodes (the curvature of a ring) is not blown up. Default
    /// 0.05.
    pub min_std: f64,
}

impl Default for StateParams {
    fn default() -> Self {
        Self {
            lookahead_m: 1.0,
            min_std: 0.05,
        }
    }
}

/// The saturating cost 1 − exp(−½ Σ ((xᵢ − tᵢ)/wᵢ)²) on speed, lateral offset and heading
/// error (yaw rate and curvature are free): driving at `target_speed` along the centreline is
/// progress, and the lateral and heading widths make the cost saturate towards the walls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostParams {
    /// Target forward speed (m/s). Default 2.0.
    pub target_speed: f64,
    /// Width of the cost in speed (m/s). Default 1.5.
    pub speed_width: f64,
    /// Width of the cost in lateral offset (m). Default 0.5.
    pub lateral_width: f64,
    /// Width of the cost in heading error (rad). Default 0.5.
    pub heading_width: f64,
}

impl Default for CostParams {
    fn default() -> Self {
        Self {
            target_speed: 2.0,
            speed_width: 1.5,
            lateral_width: 0.5,
            heading_width: 0.5,
        }
    }
}

/// Where training episodes start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrainStart {
    /// A random drivable pose (the env's training mode).
    Random,
    /// The grid (the evaluation start).
    Grid,
}

/// The PILCO loop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnParams {
    /// Episodes of random actions before the first model is fitted. Default 2.
    pub initial_episodes: usize,
    /// Random actions: the motor is uniform in this range (a car that brakes half the time
    /// never moves), the steering uniform in [−1, 1]. Default [0.3, 1.0].
    pub random_motor: [f64; 2],
    /// Agent steps one random action is held for (smoother, more informative excursions).
    /// Default 3.
    pub random_hold: usize,
    /// Agent steps of a training episode at most (it also ends at a wall). Default 60.
    pub episode_steps: usize,
    /// Prediction horizon H of the policy optimisation (agent steps). Default 40.
    pub horizon: usize,
    /// Where training episodes start. Default `random`.
    pub train_start: TrainStart,
    /// Smallest standard deviation of the initial-state belief per standardised state: the
    /// belief is the start states' mean and variance, floored by this. Default 0.1.
    pub start_std_floor: f64,
    /// Basis functions of the RBF policy. Default 20.
    pub basis_functions: usize,
    /// L-BFGS iterations of the policy optimisation per learning iteration. Default 30.
    pub policy_iters: usize,
    /// GP hyperparameter restarts per output. Default 2.
    pub gp_restarts: usize,
    /// L-BFGS iterations per restart of the GP fit. Default 100.
    pub gp_iters: usize,
    /// Transitions above which the FITC sparse GP replaces the exact one. Default 300.
    pub sparse_above: usize,
    /// Inducing inputs of the FITC model. Default 150.
    pub inducing: usize,
}

impl Default for LearnParams {
    fn default() -> Self {
        Self {
            initial_episodes: 2,
            random_motor: [0.3, 1.0],
            random_hold: 3,
            episode_steps: 60,
            horizon: 40,
            train_start: TrainStart::Random,
            start_std_floor: 0.1,
            basis_functions: 20,
            policy_iters: 30,
            gp_restarts: 2,
            gp_iters: 100,
            sparse_above: 300,
            inducing: 150,
        }
    }
}

/// The schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunParams {
    /// Real interaction budget (agent steps, random and policy episodes together). Default
    /// 3000.
    pub steps: u64,
    /// Learning iterations between evaluations on the paper's protocol. Default 2.
    pub eval_every: u64,
    /// Episodes per evaluation. Default 5.
    pub eval_episodes: usize,
    /// Checkpoints kept. Default 2.
    pub keep_checkpoints: usize,
}

impl Default for RunParams {
    fn default() -> Self {
        Self {
            steps: 3000,
            eval_every: 2,
            eval_episodes: 5,
            keep_checkpoints: 2,
        }
    }
}

/// The whole configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PilcoConfig {
    /// The simulator; `env.action_repeat` sets the controller period (one agent step).
    pub env: EnvParams,
    /// The centreline state.
    pub state: StateParams,
    /// The cost.
    pub cost: CostParams,
    /// The learning loop.
    pub learn: LearnParams,
    /// The schedule.
    pub run: RunParams,
}

impl PilcoConfig {
    /// `sources` (preset names or TOML files) stacked, then `overrides` (`section.key=value`).
    ///
    /// # Errors
    /// [`PilcoRacingError::Config`] naming the source and the bad key or value.
    pub fn load_stack(sources: &[String], overrides: &[String]) -> Result<Self> {
        let resolved = run::preset::resolve(&PRESETS, sources, overrides)?;
        Self::from_table(resolved.table, &resolved.origin)
    }

    /// Reads a resolved configuration (a run's or a checkpoint's `config.toml`).
    ///
    /// # Errors
    /// As [`PilcoConfig::load_stack`].
    pub fn from_resolved_toml(text: &str, origin: &str) -> Result<Self> {
        let mut table: toml::Table = text
            .parse()
            .map_err(|e| PilcoRacingError::Config(format!("{origin}: {e}")))?;
        racing_sim::legacy::upgrade_resolved_env(&mut table);
        Self::from_table(table, origin)
    }

    fn from_table(table: toml::Table, origin: &str) -> Result<Self> {
        if let Some(key) = eval::config_text::non_finite_key(&table, "") {
            return Err(PilcoRacingError::Config(format!(
                "{origin}: {key}: must be a finite number"
            )));
        }
        let config: PilcoConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| PilcoRacingError::Config(format!("{origin}: {e}")))?;
        config
            .validate()
            .map_err(|e| PilcoRacingError::Config(format!("{origin}: {e}")))?;
        Ok(config)
    }

    /// The resolved configuration as TOML (a run's `config.toml`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    /// Checks the values, naming the first bad key and its value.
    ///
    /// # Errors
    /// The key, its value and why, as a message.
    pub fn validate(&self) -> Result<(), String> {
        self.env.validate().map_err(|e| format!("env: {e}"))?;
        let l = &self.learn;
        for (key, v) in [
            ("learn.initial_episodes", l.initial_episodes),
            ("learn.random_hold", l.random_hold),
            ("learn.episode_steps", l.episode_steps),
            ("learn.horizon", l.horizon),
            ("learn.basis_functions", l.basis_functions),
            ("learn.gp_restarts", l.gp_restarts),
            ("learn.inducing", l.inducing),
            ("run.eval_every", self.run.eval_every as usize),
            ("run.eval_episodes", self.run.eval_episodes),
            ("run.keep_checkpoints", self.run.keep_checkpoints),
        ] {
            if v == 0 {
                return Err(format!("{key} = 0: must be at least 1"));
            }
        }
        if l.horizon > l.episode_steps {
            return Err(format!(
                "learn.horizon = {} exceeds learn.episode_steps = {}: the real episode must \
                 cover the predicted one to compare their costs",
                l.horizon, l.episode_steps
            ));
        }
        let [lo, hi] = l.random_motor;
        if !(-1.0..=1.0).contains(&lo) || !(-1.0..=1.0).contains(&hi) || lo > hi {
            return Err(format!(
                "learn.random_motor = [{lo}, {hi}]: must be an interval within [-1, 1]"
            ));
        }
        let c = &self.cost;
        for (key, v) in [
            ("cost.speed_width", c.speed_width),
            ("cost.lateral_width", c.lateral_width),
            ("cost.heading_width", c.heading_width),
            ("learn.start_std_floor", l.start_std_floor),
            ("state.min_std", self.state.min_std),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(format!("{key} = {v}: must be positive"));
            }
        }
        if self.state.lookahead_m.is_nan() || self.state.lookahead_m < 0.0 {
            return Err(format!(
                "state.lookahead_m = {}: must be non-negative",
                self.state.lookahead_m
            ));
        }
        Ok(())
    }

    /// The agent step (s): the controller period.
    pub fn agent_dt(&self) -> f64 {
        f64::from(self.env.physics_dt) * f64::from(self.env.action_repeat)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_preset_loads_and_bad_values_name_their_key() {
        let c = PilcoConfig::load_stack(&["pilco".into()], &[]).unwrap();
        assert!(c.validate().is_ok());
        let e = PilcoConfig::load_stack(&["pilco".into()], &["learn.horizon=0".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("learn.horizon = 0"), "{e}");
        let e = PilcoConfig::load_stack(&["pilco".into()], &["cost.lateral_width=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cost.lateral_width = -1"), "{e}");
        let e = PilcoConfig::load_stack(&["pilco".into()], &["learn.nonsense=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("nonsense"), "{e}");
        let e = PilcoConfig::load_stack(&["pilco".into()], &["learn.train_start=\"pit\"".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("pit"), "{e}");
    }

    #[test]
    fn the_resolved_config_reads_back_equal() {
        let c = PilcoConfig::load_stack(&["pilco".into()], &["learn.horizon=12".into()]).unwrap();
        let back = PilcoConfig::from_resolved_toml(&c.to_toml(), "config.toml").unwrap();
        assert_eq!(c, back);
    }
}
