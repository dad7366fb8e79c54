//! Several environments stepped in parallel, one contiguous part per thread, with automatic
//! reset.

use std::sync::Arc;

pub use spin_team::{Team, SPIN_BEFORE_PARK};

use crate::env::{Action, Obs, Outcome, RacingEnv, Step};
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

/// The result of stepping one member of a [`VecEnv`] in place ([`VecEnv::step_with_into`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VecOutcome {
    /// The step without its observation.
    pub outcome: Outcome,
    /// When the step ended the episode, that episode's final observation; the caller's
    /// observation buffer then holds the first observation of the next one.
    pub final_obs: Option<Obs>,
}

/// `n` environments on one track sharing the wall geometry, stepped in parallel.
///
/// Environment `i` is seeded with `seed + i` at construction and then continues its own random
/// stream across resets, so a run is reproducible for a given seed and size whatever the thread
/// count.
pub struct VecEnv {
    envs: Vec<RacingEnv>,
    /// The helper threads: one fewer than the parts a step is split into, since the calling
    /// thread steps the first part itself.
    team: Team,
}

impl VecEnv {
    /// Creates `n` environments stepped by `threads` threads (0 = one per available core): the
    /// calling thread and `threads − 1` helpers, which spin for up to
    /// [`SPIN_BEFORE_PARK`] between steps and then sleep.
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
        let team = Team::new(parts.saturating_sub(1)).map_err(|e| SimError::InvalidParam {
            name: "threads",
            why: format!("could not start {} helper threads: {e}", parts - 1),
        })?;
        Ok(Self { envs, team })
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
        let mut unit = vec![(); self.envs.len()];
        self.map_parts(&mut unit, |env, _, i| {
            env.reset(Some(seed.wrapping_add(i as u64)))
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

    /// [`VecEnv::step`] in place: environment `i` steps with `actions[i]`, `obs[i]` is
    /// overwritten with the observation to act on next and `out[i]` gets the rest of the step,
    /// as [`VecEnv::step_with_into`] describes.
    ///
    /// # Errors
    /// As [`VecEnv::step_with_into`].
    pub fn step_into(
        &mut self,
        actions: &[Action],
        obs: &mut [Obs],
        out: &mut [VecOutcome],
    ) -> Result<(), SimError> {
        self.check_len(actions.len())?;
        let mut actions = actions.to_vec();
        self.step_parts_into(&mut actions, obs, out, |&mut a, _| a)
    }

    /// [`VecEnv::step_with`] in place: policy `i` acts on `obs[i]`, which is then overwritten
    /// with the observation to act on next (the reset observation when the episode ended, whose
    /// final observation goes to `out[i].final_obs`), and `out[i]` gets the rest of the step.
    /// The scans stay in the caller's buffers instead of being allocated on the environments'
    /// threads and freed on the caller's, which is what keeps two threads near twice one
    /// (docs/racing-sim.md, "`VecEnv` on two threads"). The same numbers as `step_with`.
    ///
    /// # Errors
    /// [`SimError::ActionCount`] when a slice's length is not [`VecEnv::len`]; otherwise the
    /// first environment's error (a non-finite action), after every environment has stepped.
    pub fn step_with_into<P: Policy + Send>(
        &mut self,
        policies: &mut [P],
        obs: &mut [Obs],
        out: &mut [VecOutcome],
    ) -> Result<(), SimError> {
        self.check_len(policies.len())?;
        self.step_parts_into(policies, obs, out, |p, obs| p.act(obs))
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

    /// Steps environment `i` with `act(&mut inputs[i], i)`, resetting it when its episode ends.
    fn step_parts<T: Send>(
        &mut self,
        inputs: &mut [T],
        act: impl Fn(&mut T, usize) -> Action + Sync,
    ) -> Result<Vec<VecStep>, SimError> {
        self.map_parts(inputs, |env, input, i| {
            env.step(act(input, i)).map(|step| {
                let reset_obs = step.done().then(|| env.reset(None));
                VecStep { step, reset_obs }
            })
        })
        .into_iter()
        .collect()
    }

    /// Steps environment `i` with `act(&mut inputs[i], &obs[i])` into `obs[i]` and `out[i]`,
    /// resetting it when its episode ends.
    fn step_parts_into<T: Send>(
        &mut self,
        inputs: &mut [T],
        obs: &mut [Obs],
        out: &mut [VecOutcome],
        act: impl Fn(&mut T, &Obs) -> Action + Sync,
    ) -> Result<(), SimError> {
        self.check_len(obs.len())?;
        self.check_len(out.len())?;
        let mut buffers: Vec<_> = inputs.iter_mut().zip(obs).zip(out).collect();
        self.map_parts(&mut buffers, |env, ((input, obs), out), _| {
            env.step_into(act(input, obs), obs, &mut out.outcome)?;
            out.final_obs = out
                .outcome
                .done()
                .then(|| std::mem::replace(&mut **obs, env.reset(None)));
            Ok(())
        })
        .into_iter()
        .collect()
    }

    /// `f(&mut envs[i], &mut inputs[i], i)` for every environment, in contiguous parts, one per
    /// thread: the calling thread does the first part itself while the helpers do the others.
    fn map_parts<T: Send, O: Send>(
        &mut self,
        inputs: &mut [T],
        f: impl Fn(&mut RacingEnv, &mut T, usize) -> O + Sync,
    ) -> Vec<O> {
        let mut jobs: Vec<(&mut RacingEnv, &mut T, Option<O>)> = self
            .envs
            .iter_mut()
            .zip(inputs)
            .map(|(env, input)| (env, input, None))
            .collect();
        self.team.for_each_chunk(&mut jobs, |first, chunk| {
            for (k, (env, input, out)) in chunk.iter_mut().enumerate() {
                *out = Some(f(env, input, first + k));
            }
        });
        jobs.into_iter()
            .map(|(_, _, out)| out.expect("every environment was stepped"))
            .collect()
    }
}
