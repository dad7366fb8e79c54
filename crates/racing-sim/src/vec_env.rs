//! Several environments stepped in parallel on a rayon pool, with automatic reset.

use std::sync::Arc;

use rayon::prelude::*;

use crate::env::{Action, Obs, RacingEnv, Step};
use crate::params::{EnvParams, EpisodeMode};
use crate::track::Track;
use crate::SimError;

/// The result of stepping one member of a [`VecEnv`].
#[derive(Clone, Debug, PartialEq)]
pub struct VecStep {
    /// The step as the environment returned it. When it ended the episode, `step.obs` is the
    /// final observation of that episode.
    pub step: Step,
    /// When the episode ended, the first observation of the next one (the environment has
    /// already been reset); the policy acts on this one next.
    pub reset_obs: Option<Obs>,
}

impl VecStep {
    /// The observation the policy should act on next.
    pub fn next_obs(&self) -> &Obs {
        self.reset_obs.as_ref().unwrap_or(&self.step.obs)
    }
}

/// `n` environments on one track sharing the wall geometry, stepped in parallel.
///
/// Environment `i` is seeded with `seed + i` at construction and then continues its own random
/// stream across resets, so a run is reproducible for a given seed and size whatever the thread
/// count.
pub struct VecEnv {
    envs: Vec<RacingEnv>,
    pool: rayon::ThreadPool,
}

impl VecEnv {
    /// Creates `n` environments on `threads` worker threads (0 = rayon's default).
    pub fn new(
        track: Arc<Track>,
        params: EnvParams,
        mode: EpisodeMode,
        n: usize,
        threads: usize,
    ) -> Result<Self, SimError> {
        if n == 0 {
            return Err(SimError::InvalidParam {
                name: "n",
                why: "a VecEnv needs at least one environment".into(),
            });
        }
        let first = RacingEnv::new(track.clone(), params.clone(), mode)?;
        let caster = first.caster().clone();
        let mut envs = vec![first];
        for _ in 1..n {
            envs.push(RacingEnv::with_caster(
                track.clone(),
                caster.clone(),
                params.clone(),
                mode,
            ));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SimError::InvalidParam {
                name: "threads",
                why: e.to_string(),
            })?;
        Ok(Self { envs, pool })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false: a `VecEnv` has at least one environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[RacingEnv] {
        &self.envs
    }

    /// Resets every environment; environment `i` is reseeded with `seed + i`.
    pub fn reset(&mut self, seed: u64) -> Vec<Obs> {
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .enumerate()
                .map(|(i, env)| env.reset(Some(seed.wrapping_add(i as u64))))
                .collect()
        })
    }

    /// Steps every environment with its action; finished episodes are reset automatically.
    pub fn step(&mut self, actions: &[Action]) -> Result<Vec<VecStep>, SimError> {
        if actions.len() != self.envs.len() {
            return Err(SimError::ActionCount {
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions)
                .map(|(env, &action)| {
                    let step = env.step(action)?;
                    let reset_obs = step.done().then(|| env.reset(None));
                    Ok(VecStep { step, reset_obs })
                })
                .collect()
        })
    }
}
