//! Experience from a [`VecEnv`]: the learners' input vectors, actions mapped onto the car,
//! rewards, and how each episode ended.

use std::sync::Arc;

use nn::Tensor;
use racing_sim::{EpisodeMode, Track, VecEnv};
use serde::{Deserialize, Serialize};

use crate::config::MfConfig;
use crate::obs::{ObsEncoder, RunningNorm};
use crate::MfError;

/// One step of every environment.
#[derive(Clone, Debug)]
pub struct Transition {
    /// The inputs the actions were chosen on, `[n, d]`.
    pub obs: Tensor,
    /// The learner's actions (before clipping into `[-1, 1]`).
    pub actions: Vec<[f32; 2]>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// The episode ended inside the MDP (a wall hit): no bootstrap.
    pub terminated: Vec<bool>,
    /// The episode hit its time limit: bootstrap from `next_obs`.
    pub truncated: Vec<bool>,
    /// The inputs after the step, `[n, d]`: for an environment whose episode ended, the last
    /// observation of that episode (the next episode's first one is in [`Collector::obs`]).
    pub next_obs: Tensor,
}

/// Finished training episodes since the last [`Collector::take_episodes`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// Episodes finished.
    pub count: u32,
    /// Of them, ended by a wall hit.
    pub crashes: u32,
    /// Mean return.
    pub mean_return: f32,
    /// Mean length (agent steps).
    pub mean_length: f32,
    /// Mean best lap progress (the paper's metric, here on training episodes).
    pub mean_progress: f32,
}

/// The training environments and the input pipeline of a run.
pub struct Collector {
    env: VecEnv,
    encoder: ObsEncoder,
    norm: Option<RunningNorm>,
    action: crate::config::ActionParams,
    raw: Vec<f32>,
    obs: Tensor,
    steps: u64,
    returns: Vec<f32>,
    episodes: Vec<(f32, u32, f32, bool)>,
}

impl Collector {
    /// `config.run.envs` training environments on `track`.
    ///
    /// # Errors
    /// [`MfError::Sim`] or [`MfError::Config`] for unusable parameters.
    pub fn new(config: &MfConfig, track: Arc<Track>) -> Result<Self, MfError> {
        let env = VecEnv::new(
            track,
            config.env.clone(),
            EpisodeMode::Train,
            config.run.envs,
            config.run.threads,
        )?;
        let encoder = ObsEncoder::new(&config.env, &config.obs)?;
        let d = encoder.dim();
        let n = config.run.envs;
        Ok(Self {
            env,
            norm: config
                .obs
                .normalize
                .then(|| RunningNorm::new(d, config.obs.clip)),
            encoder,
            action: config.action.clone(),
            raw: vec![0.0; n * d],
            obs: Tensor::zeros([n, d]),
            steps: 0,
            returns: vec![0.0; n],
            episodes: Vec::new(),
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.env.len()
    }

    /// Always false: a collector has at least one environment.
    pub fn is_empty(&self) -> bool {
        self.env.is_empty()
    }

    /// Length of an input vector.
    pub fn dim(&self) -> usize {
        self.encoder.dim()
    }

    /// Agent steps taken so far, summed over the environments.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The inputs the next actions are chosen on, `[n, d]`.
    pub fn obs(&self) -> &Tensor {
        &self.obs
    }

    /// The observation statistics, when the run standardises its inputs.
    pub fn norm(&self) -> Option<&RunningNorm> {
        self.norm.as_ref()
    }

    /// The scan encoder.
    pub fn encoder(&self) -> &ObsEncoder {
        &self.encoder
    }

    /// Restores the counters and statistics of a checkpoint.
    pub fn restore(&mut self, steps: u64, norm: Option<RunningNorm>) {
        self.steps = steps;
        self.norm = norm;
    }

    /// Starts a new episode in every environment (environment `i` reseeded with `seed + i`);
    /// unfinished episodes are dropped from the statistics.
    ///
    /// # Errors
    /// [`MfError::Obs`] for a scan that cannot be encoded.
    pub fn reset(&mut self, seed: u64) -> Result<(), MfError> {
        let obs = self.env.reset(seed);
        let d = self.dim();
        for (i, o) in obs.iter().enumerate() {
            self.encoder
                .encode(&o.scan, &mut self.raw[i * d..(i + 1) * d])?;
        }
        self.returns.iter_mut().for_each(|r| *r = 0.0);
        self.observe(&(0..self.len()).collect::<Vec<_>>());
        self.obs = self.inputs();
        Ok(())
    }

    /// Adds rows of `raw` to the observation statistics (where the run keeps them).
    fn observe(&mut self, rows: &[usize]) {
        let d = self.dim();
        if let Some(norm) = &mut self.norm {
            let picked: Vec<f32> = rows
                .iter()
                .flat_map(|&i| self.raw[i * d..(i + 1) * d].iter().copied())
                .collect();
            norm.update(&picked);
        }
    }

    /// The inputs of the scans in `raw`, standardised if the run standardises.
    fn inputs(&self) -> Tensor {
        let mut rows = self.raw.clone();
        if let Some(norm) = &self.norm {
            norm.apply(&mut rows);
        }
        Tensor::from_vec(rows, [self.len(), self.dim()])
    }

    /// Steps every environment with `actions` (in `[-1, 1]`, clipped, the motor mapped onto
    /// `action.motor_range`).
    ///
    /// # Errors
    /// [`MfError::Config`] for a non-finite action, [`MfError::Sim`], [`MfError::Obs`].
    pub fn step(&mut self, actions: Vec<[f32; 2]>) -> Result<Transition, MfError> {
        if let Some(bad) = actions.iter().find(|a| !a.iter().all(|v| v.is_finite())) {
            return Err(MfError::Diverged(format!(
                "the policy chose the action {bad:?}"
            )));
        }
        let env_actions: Vec<[f32; 2]> = actions.iter().map(|&a| self.action.to_env(a)).collect();
        let steps = self.env.step(&env_actions)?;
        let (n, d) = (self.len(), self.dim());
        self.steps += n as u64;
        let mut rewards = Vec::with_capacity(n);
        let mut terminated = Vec::with_capacity(n);
        let mut truncated = Vec::with_capacity(n);
        for (i, s) in steps.iter().enumerate() {
            let st = &s.step;
            self.encoder
                .encode(&st.obs.scan, &mut self.raw[i * d..(i + 1) * d])?;
            rewards.push(st.reward);
            terminated.push(st.terminated);
            truncated.push(st.truncated && !st.terminated);
            self.returns[i] += st.reward;
            if st.done() {
                let info = &st.info;
                self.episodes.push((
                    self.returns[i],
                    info.steps,
                    info.best_lap_progress,
                    st.terminated,
                ));
                self.returns[i] = 0.0;
            }
        }
        // The last observation of each step (for bootstrapping), then the first observation of
        // the next episode where one ended: both are standardised with the statistics that
        // include them, as CleanRL's wrapper does for every observation it returns.
        self.observe(&(0..n).collect::<Vec<_>>());
        let next_obs = self.inputs();
        let mut reset = Vec::new();
        for (i, s) in steps.iter().enumerate() {
            if let Some(o) = &s.reset_obs {
                self.encoder
                    .encode(&o.scan, &mut self.raw[i * d..(i + 1) * d])?;
                reset.push(i);
            }
        }
        self.observe(&reset);
        let current = if reset.is_empty() {
            next_obs.clone()
        } else {
            self.inputs()
        };
        let obs = std::mem::replace(&mut self.obs, current);
        Ok(Transition {
            obs,
            actions,
            rewards,
            terminated,
            truncated,
            next_obs,
        })
    }

    /// The statistics of the episodes finished since the last call.
    pub fn take_episodes(&mut self) -> EpisodeStats {
        let eps = std::mem::take(&mut self.episodes);
        if eps.is_empty() {
            return EpisodeStats::default();
        }
        let n = eps.len() as f32;
        EpisodeStats {
            count: eps.len() as u32,
            crashes: eps.iter().filter(|e| e.3).count() as u32,
            mean_return: eps.iter().map(|e| e.0).sum::<f32>() / n,
            mean_length: eps.iter().map(|e| e.1 as f32).sum::<f32>() / n,
            mean_progress: eps.iter().map(|e| e.2).sum::<f32>() / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collector(sets: &[&str]) -> Collector {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let config = MfConfig::load("ppo", &sets).unwrap();
        let track = Arc::new(Track::ring(3.8, 6.2, 0.05).unwrap());
        let mut c = Collector::new(&config, track).unwrap();
        c.reset(0).unwrap();
        c
    }

    #[test]
    fn a_non_finite_action_is_refused_naming_it() {
        let mut c = collector(&["run.envs=2", "obs.rays=36"]);
        let e = c.step(vec![[0.5, 0.0], [f32::NAN, 0.0]]).unwrap_err();
        assert!(matches!(e, MfError::Diverged(_)), "{e}");
        assert!(e.to_string().contains("NaN"), "{e}");
        assert_eq!(c.steps(), 0, "nothing was stepped");
    }

    #[test]
    fn a_crash_terminates_and_the_next_episode_starts_at_once() {
        let mut c = collector(&["run.envs=1", "obs.rays=36"]);
        // Full throttle straight ahead leaves the 5 m ring within a few metres.
        for _ in 0..200 {
            let t = c.step(vec![[1.0, 0.0]]).unwrap();
            if t.terminated[0] {
                assert!(!t.truncated[0]);
                assert_ne!(
                    t.next_obs.data(),
                    c.obs().data(),
                    "the reset observation is next"
                );
                let e = c.take_episodes();
                assert_eq!((e.count, e.crashes), (1, 1));
                return;
            }
        }
        panic!("driving straight never hit the wall");
    }
}
