//! Several environments stepped in parallel on a rayon pool, with automatic reset.

use std::sync::Arc;

use rayon::prelude::*;

use crate::env::{Action, Obs, RacingEnv, Step};
use crate::params::{EnvParams, EpisodeMode};
use crate::policy::Policy;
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

    /// [`VecStep::next_obs`], taken out of the step without a copy.
    pub fn into_next_obs(self) -> Obs {
        self.reset_obs.unwrap_or(self.step.obs)
    }
}

/// `n` environments on one track sharing the wall geometry, stepped in parallel.
///
/// Environment `i` is seeded with `seed + i` at construction and then continues its own random
/// stream across resets, so a run is reproducible for a given seed and size whatever the thread
/// count.
pub struct VecEnv {
    envs: Vec<RacingEnv>,
    /// The helpers: one thread fewer than the parts a step is split into, since the calling
    /// thread steps the first part itself.
    pool: rayon::ThreadPool,
    /// Parts a step is split into (the thread count asked for).
    parts: usize,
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
        let parts = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(parts.saturating_sub(1).max(1))
            .build()
            .map_err(|e| SimError::InvalidParam {
                name: "threads",
                why: e.to_string(),
            })?;
        Ok(Self { envs, pool, parts })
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
        self.check_len(actions.len())?;
        let mut actions = actions.to_vec();
        self.step_parts(&mut actions, |&mut a, _| a)
    }

    /// Lets each environment's policy choose its action on `obs[i]` (the observations the last
    /// step or reset returned) and steps it, all on the environment's thread: the whole agent
    /// step runs in parallel, not only the simulation. Finished episodes are reset
    /// automatically; call [`Policy::reset`] for those yourself if the policy keeps state.
    pub fn step_with<P: Policy + Send>(
        &mut self,
        policies: &mut [P],
        obs: &[Obs],
    ) -> Result<Vec<VecStep>, SimError> {
        self.check_len(policies.len())?;
        self.check_len(obs.len())?;
        self.step_parts(policies, |p, i| p.act(&obs[i]))
    }

    fn check_len(&self, got: usize) -> Result<(), SimError> {
        if got != self.envs.len() {
            return Err(SimError::ActionCount {
                expected: self.envs.len(),
                got,
            });
        }
        Ok(())
    }

    /// Steps environment `i` with `act(&mut inputs[i], i)`, in contiguous parts, one per thread:
    /// the calling thread steps the first part itself while the pool's threads step the others.
    fn step_parts<T: Send>(
        &mut self,
        inputs: &mut [T],
        act: impl Fn(&mut T, usize) -> Action + Sync,
    ) -> Result<Vec<VecStep>, SimError> {
        let n = self.envs.len();
        let per = n.div_ceil(self.parts.min(n));
        let mut out: Vec<Option<Result<VecStep, SimError>>> = (0..n).map(|_| None).collect();
        let act = &act;
        let run = move |first: usize,
                        envs: &mut [RacingEnv],
                        inputs: &mut [T],
                        outs: &mut [Option<Result<VecStep, SimError>>]| {
            for (i, ((env, input), slot)) in envs.iter_mut().zip(inputs).zip(outs).enumerate() {
                let action = act(input, first + i);
                *slot = Some(env.step(action).map(|step| {
                    let reset_obs = step.done().then(|| env.reset(None));
                    VecStep { step, reset_obs }
                }));
            }
        };
        let (pool, envs) = (&self.pool, &mut self.envs);
        pool.in_place_scope(|scope| {
            let mut parts = envs
                .chunks_mut(per)
                .zip(inputs.chunks_mut(per))
                .zip(out.chunks_mut(per))
                .enumerate();
            let first = parts.next();
            for (k, ((e, x), o)) in parts {
                scope.spawn(move |_| run(k * per, e, x, o));
            }
            if let Some((_, ((e, x), o))) = first {
                run(0, e, x, o);
            }
        });
        out.into_iter()
            .map(|slot| slot.expect("every environment was stepped"))
            .collect()
    }
}
