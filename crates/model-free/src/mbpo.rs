//! MBPO (Janner et al. 2019, "When to Trust Your Model") as `jannerm/mbpo` runs it: this
//! crate's SAC ([`crate::sac`]) trained mostly on short rollouts of a learned dynamics model
//! ([`crate::ensemble`]) that branch from states the car really visited.
//!
//! Per agent step (every environment's step counts one):
//! - the real transition goes into SAC's replay (the "environment pool"), the policy acting as
//!   SAC's does (uniformly random actions until `sac.learning_starts`);
//! - every `train_every` agent steps once learning has started (and at its first step): the
//!   ensemble is fitted, warm, on the whole replay (`x = [o, a]`, `y = [r, o' − o]`); the rollout
//!   length `k` is set from `rollout_schedule = [e_min, e_max, k_min, k_max]` at epoch
//!   `e = steps / epoch_length`: `k = ⌊k_min + clip((e − e_min)/(e_max − e_min), 0, 1)·(k_max −
//!   k_min)⌋` (`k_min` up to `e_min`); the model buffer is reallocated to `retain·k·rollouts`
//!   transitions when `k` changes (keeping its newest) and is never flushed otherwise; then
//!   `rollouts` start states are drawn from the replay and rolled `k` steps: `a ~ π(·|o)`, a random
//!   elite per row, `[r, Δ] ~ N(μ, σ²)`, `o' = o + Δ`, each transition `(o, a, r, d, o')` stored
//!   with `d = γ`, or 0 and the row dropped when the car crashed;
//! - `updates_per_step` SAC updates, each on `round(real_ratio·B)` replay rows followed by
//!   `B − round(real_ratio·B)` model-buffer rows (13 + 243 at the defaults).
//!
//! The termination function: the car crashed when the model's next observation has a ray (an
//! input `v = range/range_max − 0.5` of the min-pooled scan, [`crate::obs`]) closer than
//! `crash_range` metres: `min_j v_j < crash_range / range_max − 0.5`. The simulator's scans are
//! clipped up to `env.lidar.range_min` (0.25 m), so a car touching a wall reads 0.25 m; the
//! default 0.3 m leaves the model's noise a margin. It needs the raw vector (`obs.normalize =
//! false`).
//!
//! With `real_ratio = 1` no model is fitted or rolled out and the loop is SAC's, draw for draw
//! (the ensemble and the rollouts have their own generator).

use std::path::Path;

use eval::{ActMode, RngState};
use nn::{ParamStore, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::algorithm::{check_finite, mean_metrics, Algorithm, Metrics};
use crate::checkpoint::{load_json, save_json};
use crate::collect::Collector;
use crate::config::{at_least_one, positive, unit_interval};
pub use crate::ensemble::EnsembleParams;
use crate::ensemble::{Ensemble, FitReport};
use crate::experience::{load_learner, save_learner, Experience};
use crate::replay::{Batch, Replay};
use crate::sac::{Sac, SacParams};
use crate::MfError;
use run::Learner;

/// MBPO's hyperparameters (the `[mbpo]` table; SAC's are `[sac]`). Defaults: `jannerm/mbpo`'s
/// (`examples/config/*/0.py`, `mbpo.py`) where this CPU affords them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MbpoParams {
    /// SAC updates per agent step, G (it replaces `sac.updates_per_step`). Default 10 (the
    /// reference's `n_train_repeat` is 20; mbrl-lib runs 10 or fewer for cost).
    pub updates_per_step: f32,
    /// Share of real transitions in a SAC batch. Default 0.05.
    pub real_ratio: f32,
    /// Agent steps between fits of the model (and rollouts). Default 250.
    pub train_every: u64,
    /// Rollouts started after each fit (`rollout_batch_size`). Default 10,000 (the reference's
    /// 100,000 is 10× the cost).
    pub rollouts: usize,
    /// Fits whose rollouts the model buffer keeps: it holds `retain·k·rollouts` transitions.
    /// Default 4 (the reference's `model_retain_epochs = 1` epoch of 1000 steps, 4 fits).
    pub retain: usize,
    /// Agent steps per epoch of the rollout schedule. Default 1,000.
    pub epoch_length: u64,
    /// `[e_min, e_max, k_min, k_max]`: the rollout length grows linearly from `k_min` at epoch
    /// `e_min` to `k_max` at `e_max`. Default [20, 100, 1, 1] (`mbpo.py`'s; Hopper's is
    /// [20, 100, 1, 15]).
    pub rollout_schedule: [u64; 4],
    /// A model state whose nearest ray is closer than this (m) is a crash: the rollout ends there
    /// without a bootstrap. Default 0.3.
    pub crash_range: f32,
    /// The dynamics model.
    pub model: EnsembleParams,
}

impl Default for MbpoParams {
    fn default() -> Self {
        Self {
            updates_per_step: 10.0,
            real_ratio: 0.05,
            train_every: 250,
            rollouts: 10_000,
            retain: 4,
            epoch_length: 1_000,
            rollout_schedule: [20, 100, 1, 1],
            crash_range: 0.3,
            model: EnsembleParams::default(),
        }
    }
}

impl MbpoParams {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self) -> Result<(), String> {
        positive(&[
            ("mbpo.updates_per_step", self.updates_per_step),
            ("mbpo.crash_range", self.crash_range),
        ])?;
        unit_interval(&[("mbpo.real_ratio", self.real_ratio)])?;
        at_least_one(&[
            ("mbpo.train_every", self.train_every as usize),
            ("mbpo.rollouts", self.rollouts),
            ("mbpo.retain", self.retain),
            ("mbpo.epoch_length", self.epoch_length as usize),
        ])?;
        let [e_min, e_max, k_min, k_max] = self.rollout_schedule;
        if e_min >= e_max || k_min == 0 || k_max == 0 {
            return Err(format!(
                "mbpo.rollout_schedule: [{e_min}, {e_max}, {k_min}, {k_max}] needs e_min < e_max \
                 and lengths of at least 1"
            ));
        }
        self.model.validate("mbpo.model")
    }

    /// The rollout length at `epoch`.
    pub fn rollout_length(&self, epoch: u64) -> usize {
        let [e_min, e_max, k_min, k_max] = self.rollout_schedule.map(|v| v as f64);
        let t = ((epoch as f64 - e_min) / (e_max - e_min)).clamp(0.0, 1.0);
        (k_min + t * (k_max - k_min)).floor() as usize
    }

    /// Replay rows and model rows of a batch of `batch`.
    pub fn split(&self, batch: usize) -> (usize, usize) {
        let real = ((batch as f32 * self.real_ratio).round() as usize).min(batch);
        (real, batch - real)
    }
}

/// What a checkpoint keeps besides SAC's state, the weights and the model buffer.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct MbpoState {
    rng: RngState,
    k: usize,
    fitted: bool,
    elites: Vec<usize>,
}

/// An MBPO learner.
pub struct Mbpo {
    params: MbpoParams,
    sac: Sac,
    model: Ensemble,
    buffer: Replay,
    /// The ensemble's and the rollouts' generator.
    rng: ChaCha8Rng,
    k: usize,
    fitted: bool,
    gamma: f32,
    crash_below: f32,
}

impl Mbpo {
    /// A learner for `dim`-long inputs of a LiDAR with `range_max` and `envs` environments; its
    /// SAC is `Sac::new(sac, …, seed)` with `updates_per_step` G.
    pub fn new(
        params: &MbpoParams,
        sac: &SacParams,
        (dim, range_max): (usize, f32),
        envs: usize,
        seed: u64,
    ) -> Self {
        let sac_params = SacParams {
            updates_per_step: params.updates_per_step,
            ..sac.clone()
        };
        let mut sac = Sac::new(&sac_params, dim, envs, seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4D42_504F_4D42_504F);
        let model = Ensemble::new(
            sac.store_mut(),
            "model",
            (dim + 2, dim + 1),
            &params.model,
            &mut rng,
        );
        let k = params.rollout_length(0);
        Self {
            buffer: Replay::new(dim, params.retain * k * params.rollouts),
            params: params.clone(),
            sac,
            model,
            rng,
            k,
            fitted: false,
            gamma: sac_params.gamma,
            crash_below: params.crash_range / range_max - 0.5,
        }
    }

    /// The parameters (SAC's and the model's).
    pub fn store(&self) -> &ParamStore {
        self.sac.store()
    }

    /// The rollout length in use.
    pub fn rollout_length(&self) -> usize {
        self.k
    }

    /// The model buffer.
    pub fn model_buffer(&self) -> &Replay {
        &self.buffer
    }

    /// Fits the ensemble on the whole replay, sets `k` for `steps` and rolls the model out.
    fn fit_and_roll(&mut self, steps: u64, m: &mut Metrics) -> Result<(), MfError> {
        let (exp, _, _) = self.sac.parts();
        let (x, y) = model_data(exp.replay());
        let report: FitReport = self
            .model
            .fit(self.sac.store_mut(), &x, &y, &mut self.rng)?;
        self.fitted = true;
        let elites = report
            .elites
            .iter()
            .map(|&e| f64::from(report.holdout_mse[e]));
        m.insert(
            "model_holdout_mse".into(),
            elites.sum::<f64>() / report.elites.len() as f64,
        );
        m.insert("model_epochs".into(), report.epochs as f64);
        let k = self.params.rollout_length(steps / self.params.epoch_length);
        if k != self.k {
            self.buffer
                .resize(self.params.retain * k * self.params.rollouts);
            self.k = k;
        }
        let crashes = self.rollout()?;
        m.insert("rollout_length".into(), k as f64);
        m.insert(
            "model_crashes".into(),
            crashes as f64 / self.params.rollouts as f64,
        );
        m.insert("model_buffer".into(), self.buffer.len() as f64);
        Ok(())
    }

    /// `rollouts` model rollouts of `k` steps from replay states into the model buffer; returns
    /// how many crashed.
    fn rollout(&mut self) -> Result<usize, MfError> {
        let (exp, _, _) = self.sac.parts();
        let mut obs = exp.replay().sample(self.params.rollouts, &mut self.rng).obs;
        let d = obs.dims()[1];
        let mut crashes = 0;
        for _ in 0..self.k {
            let n = obs.dims()[0];
            let noise = Tensor::randn([n, 2], 1.0, &mut self.rng);
            let (actions, _) = self.sac.sample_actions(&obs, &noise);
            let x = nn::Tensor::from_vec(
                obs.data()
                    .chunks_exact(d)
                    .zip(actions.data().chunks_exact(2))
                    .flat_map(|(o, a)| o.iter().chain(a).copied())
                    .collect(),
                [n, d + 2],
            );
            let out = self.model.sample(self.sac.store(), &x, &mut self.rng);
            if !out.all_finite() {
                return Err(MfError::Diverged(
                    "mbpo: a model rollout is not finite".into(),
                ));
            }
            let mut alive = Vec::with_capacity(n * d);
            for i in 0..n {
                let (o, y) = (
                    &obs.data()[i * d..(i + 1) * d],
                    &out.data()[i * (d + 1)..(i + 1) * (d + 1)],
                );
                let next: Vec<f32> = o.iter().zip(&y[1..]).map(|(o, dy)| o + dy).collect();
                let crashed = next.iter().copied().fold(f32::INFINITY, f32::min) < self.crash_below;
                let a = [actions.data()[2 * i], actions.data()[2 * i + 1]];
                let discount = if crashed { 0.0 } else { self.gamma };
                self.buffer.push(o, a, y[0], discount, &next);
                if crashed {
                    crashes += 1;
                } else {
                    alive.extend(next);
                }
            }
            if alive.is_empty() {
                break;
            }
            obs = Tensor::from_vec(alive.clone(), [alive.len() / d, d]);
        }
        Ok(crashes)
    }
}

/// The ensemble's training set of a replay of one-step transitions: `x = [o, a]`, `y = [r, o' −
/// o]`.
pub fn model_data(replay: &Replay) -> (Tensor, Tensor) {
    let (n, d) = (replay.len(), replay.dim());
    let (obs, next) = (replay.obs(), replay.next_obs());
    let mut x = Vec::with_capacity(n * (d + 2));
    let mut y = Vec::with_capacity(n * (d + 1));
    for i in 0..n {
        let o = &obs[i * d..(i + 1) * d];
        x.extend_from_slice(o);
        x.extend_from_slice(&replay.actions()[2 * i..2 * i + 2]);
        y.push(replay.rewards()[i]);
        y.extend(next[i * d..(i + 1) * d].iter().zip(o).map(|(b, a)| b - a));
    }
    (
        Tensor::from_vec(x, [n, d + 2]),
        Tensor::from_vec(y, [n, d + 1]),
    )
}

/// A SAC batch of `real` replay rows followed by `model` model-buffer rows; an empty model
/// buffer gives an all-real batch (as does `model = 0`, drawn exactly as SAC's
/// [`Experience::sample`]).
pub fn mixed_batch(
    replay: &Replay,
    buffer: &Replay,
    (real, model): (usize, usize),
    rng: &mut impl Rng,
) -> Batch {
    if model == 0 || buffer.is_empty() {
        return replay.sample(real + model, rng);
    }
    let b = buffer.sample(model, rng);
    if real == 0 {
        return b;
    }
    let a = replay.sample(real, rng);
    let rows = |x: &Tensor, y: &Tensor| {
        let mut dims = x.dims().to_vec();
        dims[0] += y.dims()[0];
        Tensor::from_vec([x.data(), y.data()].concat(), &dims[..])
    };
    Batch {
        obs: rows(&a.obs, &b.obs),
        actions: rows(&a.actions, &b.actions),
        rewards: rows(&a.rewards, &b.rewards),
        discounts: rows(&a.discounts, &b.discounts),
        next_obs: rows(&a.next_obs, &b.next_obs),
    }
}

impl Learner for Mbpo {
    fn params(&self) -> &ParamStore {
        self.sac.store()
    }

    fn optimisers(&self) -> Vec<(&'static str, &nn::optim::Adam)> {
        let mut opts = self.sac.optimisers();
        opts.push(("model_opt", self.model.opt()));
        opts
    }

    fn params_and_optimisers_mut(
        &mut self,
    ) -> (&mut ParamStore, Vec<(&'static str, &mut nn::optim::Adam)>) {
        let (store, mut opts) = self.sac.params_and_optimisers_mut();
        opts.push(("model_opt", self.model.opt_mut()));
        (store, opts)
    }
}

impl Algorithm for Mbpo {
    fn act(&mut self, obs: &Tensor, mode: ActMode) -> Vec<[f32; 2]> {
        self.sac.act(obs, mode)
    }

    /// SAC's loop (every environment steps until updates are due), with the model fitted and
    /// rolled out when due and the updates on mixed batches.
    fn iterate(&mut self, collector: &mut Collector) -> Result<Metrics, MfError> {
        let (mut q_m, mut pi_m, mut model_m) = (Vec::new(), Vec::new(), Metrics::new());
        let split = self.params.split(self.sac.parts().0.batch());
        let use_model = self.params.real_ratio < 1.0;
        loop {
            let before = collector.steps();
            let learning = self.sac.parts().0.learning(before);
            let actions = if learning {
                self.sac.act(collector.obs(), ActMode::Sample)
            } else {
                Experience::random_actions(collector.len(), self.sac.parts_mut().1)
            };
            let t = collector.step(actions)?;
            let now = collector.steps();
            let updates = self.sac.parts_mut().0.add(&t, now);
            let due =
                !self.fitted || now / self.params.train_every > before / self.params.train_every;
            if use_model && self.sac.parts().0.learning(now) && due {
                self.fit_and_roll(now, &mut model_m)?;
            }
            for _ in 0..updates {
                let (exp, rng, _) = self.sac.parts_mut();
                let b = mixed_batch(exp.replay(), &self.buffer, split, rng);
                self.sac.update(&b, &mut q_m, &mut pi_m)?;
            }
            if updates > 0 || !learning {
                break;
            }
        }
        let mut m = mean_metrics(&q_m);
        m.extend(mean_metrics(&pi_m));
        if !q_m.is_empty() {
            m.insert("alpha".into(), f64::from(self.sac.alpha()));
        }
        m.extend(model_m);
        check_finite("mbpo", m)
    }

    fn save(&self, dir: &Path) -> Result<(), MfError> {
        let (exp, rng, updates) = self.sac.parts();
        save_learner(dir, self, exp, rng, updates)?;
        self.buffer.save(&dir.join("model_buffer.bin"))?;
        let state = MbpoState {
            rng: RngState::of(&self.rng),
            k: self.k,
            fitted: self.fitted,
            elites: self.model.elites().to_vec(),
        };
        save_json(dir, "mbpo.json", &state)
    }

    fn load(&mut self, dir: &Path) -> Result<(), MfError> {
        let (rng, updates) = load_learner(dir, self)?;
        let (exp, sac_rng, sac_updates) = self.sac.parts_mut();
        exp.load(dir)?;
        (*sac_rng, *sac_updates) = (rng, updates);
        let s: MbpoState = load_json(dir, "mbpo.json")?;
        self.model.set_elites(s.elites)?;
        let capacity = self.params.retain * s.k * self.params.rollouts;
        self.buffer = Replay::load(&dir.join("model_buffer.bin"), self.buffer.dim(), capacity)?;
        self.rng = s.rng.restore().map_err(MfError::Checkpoint)?;
        (self.k, self.fitted) = (s.k, s.fitted);
        Ok(())
    }

    fn acting_groups(&self) -> &'static [&'static str] {
        // SAC's actor acts; the dynamics model only generates training data.
        self.sac.acting_groups()
    }

    fn on_reset(&mut self) {
        self.sac.on_reset();
    }
}
