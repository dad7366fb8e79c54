//! Environments stepped together on threads, with Gymnasium's autoreset modes; the observations
//! are written straight into the caller's (numpy) buffers.
//!
//! Gymnasium ≥ 1.0 defines three modes for what follows the step that ends an episode:
//! - `NextStep` (Gymnasium's default): that step returns the episode's last observation; the
//!   *next* `step` resets the environment instead of stepping it (its action is ignored) and
//!   returns the first observation of the new episode with reward 0, not terminated, not
//!   truncated.
//! - `SameStep`: the ending step resets at once and returns the new episode's first
//!   observation; the last one comes back in [`Outcome::final_obs`].
//! - `Disabled`: nothing resets by itself; stepping an ended environment is an error.

use std::sync::Arc;

use racing_sim::vec_env::Team;
use racing_sim::{Action, EnvParams, EpisodeMode, Info, Obs, Pose, RacingEnv, Track};

use crate::error::PyEnvError;
use crate::observation::{ObsEncoder, ObsRow};

/// What happens after the step that ends an episode (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autoreset {
    /// Reset on the following step.
    NextStep,
    /// Reset within the ending step.
    SameStep,
    /// Never reset automatically.
    Disabled,
}

/// The output buffers of a batch, `n` environments back to back; a part the observation lacks
/// has an empty buffer.
pub struct ObsBuffers<'a> {
    /// `n · n_rays` ranges.
    pub scan: &'a mut [f32],
    /// `n · image_size²` chart pixels.
    pub chart: &'a mut [u8],
    /// `n · image_size²` occupancy pixels.
    pub occupancy: &'a mut [u8],
}

/// What one environment did in a batch step.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The step's reward (0 for a `NextStep` reset).
    pub reward: f32,
    /// The episode ended inside the MDP.
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
    /// Diagnostics of the returned observation.
    pub info: Info,
    /// `SameStep` only: the last observation and info of the episode that just ended.
    pub final_obs: Option<(Obs, Info)>,
    /// `NextStep` only: this step reset the environment instead of stepping it.
    pub was_reset: bool,
}

struct Member {
    env: RacingEnv,
    /// The last episode has ended and no reset followed yet.
    ended: bool,
    /// The car's pose after the last reset or step (for rendering).
    pose: Pose,
}

/// `n` environments on one track.
pub struct Batch {
    members: Vec<Member>,
    encoder: ObsEncoder,
    track: Arc<Track>,
    autoreset: Autoreset,
    /// Helper threads; the calling thread steps the first part itself.
    team: Team,
}

/// The info of a freshly reset environment (what the race tracker starts from).
pub fn reset_info(track: &Track, obs: &Obs) -> Info {
    let projection = track.centreline.project(obs.pose.position(), None);
    let progress = projection.s / track.centreline.length;
    start_info(obs.pose, obs.velocity.speed(), progress)
}

/// The info of a car at `pose` driving at `speed` that has not stepped yet, `progress` along
/// the centreline: no laps, no collision, no time.
pub fn start_info(pose: Pose, speed: f32, progress: f32) -> Info {
    Info {
        pose,
        speed,
        progress,
        laps: 0,
        lap_progress: progress,
        best_lap_progress: progress,
        collision: false,
        wrong_way: false,
        lap_times: Vec::new(),
        time: 0.0,
        steps: 0,
        clamped_actions: 0,
    }
}

/// Splits `buf` into `n` rows of `len` values (empty rows when `len` is 0).
fn rows<T>(buf: &mut [T], len: usize, n: usize) -> Result<Vec<&mut [T]>, PyEnvError> {
    if buf.len() != len * n {
        return Err(PyEnvError::Argument(format!(
            "output buffer holds {} values, expected {n} × {len}",
            buf.len()
        )));
    }
    if len == 0 {
        return Ok((0..n).map(|_| <&mut [T]>::default()).collect());
    }
    Ok(buf.chunks_mut(len).collect())
}

/// One environment's share of a batch call.
struct Job<'a> {
    member: &'a mut Member,
    row: ObsRow<'a>,
    /// What to do: `Some(action)` steps, `None` resets.
    action: Option<Action>,
    seed: Option<u64>,
    start: Option<Pose>,
    out: Option<Result<Outcome, PyEnvError>>,
}

impl Batch {
    /// `n` environments on `track`, stepped on `threads` threads (0 = one per core, at most `n`).
    pub fn new(
        track: Arc<Track>,
        params: EnvParams,
        mode: EpisodeMode,
        encoder: ObsEncoder,
        n: usize,
        threads: usize,
        autoreset: Autoreset,
    ) -> Result<Self, PyEnvError> {
        if n == 0 {
            return Err(PyEnvError::Argument(
                "num_envs: need at least one environment".into(),
            ));
        }
        let first = RacingEnv::new(track.clone(), params.clone(), mode)?;
        let start = track.grid_starts.first().copied().unwrap_or_default();
        let mut members = vec![Member {
            env: first,
            ended: true,
            pose: start,
        }];
        for _ in 1..n {
            members.push(Member {
                env: RacingEnv::new(track.clone(), params.clone(), mode)?,
                ended: true,
                pose: start,
            });
        }
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let parts = if threads == 0 { cores } else { threads }.min(n);
        let team =
            Team::new(parts - 1).map_err(|e| PyEnvError::Argument(format!("num_threads: {e}")))?;
        Ok(Batch {
            members,
            encoder,
            track,
            autoreset,
            team,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Always false: a batch has at least one environment.
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Threads a step runs on (the calling one included).
    pub fn threads(&self) -> usize {
        self.team.parts()
    }

    /// The observation encoder.
    pub fn encoder(&self) -> &ObsEncoder {
        &self.encoder
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// The environments.
    pub fn envs(&self) -> impl Iterator<Item = &RacingEnv> {
        self.members.iter().map(|m| &m.env)
    }

    /// The pose of car `i` and its noise-free scan from there (into `scan`), for rendering.
    pub fn snapshot(&mut self, i: usize, scan: &mut [f32]) -> Pose {
        let member = &mut self.members[i];
        member.env.exact_scan(scan);
        member.pose
    }

    /// Resets the environments with `mask[i]` (all when `None`): `seeds[i]` reseeds environment
    /// `i`, `None` continues its random stream; `start` puts every reset car at that pose
    /// instead of the mode's start. Rows of environments not reset are left untouched; their
    /// info is `None`.
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
        mask: Option<&[bool]>,
        start: Option<Pose>,
        out: ObsBuffers<'_>,
    ) -> Result<Vec<Option<Info>>, PyEnvError> {
        let n = self.len();
        if seeds.len() != n || mask.is_some_and(|m| m.len() != n) {
            return Err(PyEnvError::Argument(format!(
                "reset: expected {n} seeds and mask entries (one per environment), got {} and {}",
                seeds.len(),
                mask.map_or(n, <[bool]>::len)
            )));
        }
        let selected = |i: usize| mask.is_none_or(|m| m[i]);
        let outcomes = self.run(out, |i| selected(i).then_some(None), seeds, start)?;
        Ok(outcomes.into_iter().map(|o| o.map(|o| o.info)).collect())
    }

    /// Steps every environment with its action (or resets it, under `NextStep`, when its last
    /// step ended an episode).
    pub fn step(
        &mut self,
        actions: &[Action],
        out: ObsBuffers<'_>,
    ) -> Result<Vec<Outcome>, PyEnvError> {
        let n = self.len();
        if actions.len() != n {
            return Err(PyEnvError::Action(format!(
                "expected {n} actions (one per environment), got {}",
                actions.len()
            )));
        }
        // Everything that can refuse the call is checked before any environment moves, so an
        // error leaves the batch as it was.
        let needs_reset: Vec<usize> = (0..n)
            .filter(|&i| self.members[i].ended && self.autoreset != Autoreset::NextStep)
            .collect();
        if !needs_reset.is_empty() {
            return Err(PyEnvError::NeedsReset(match self.autoreset {
                Autoreset::Disabled if n > 1 => format!(
                    "environments {needs_reset:?} need a reset: with autoreset_mode DISABLED call \
                     reset(options={{\"reset_mask\": mask}}) for them first"
                ),
                _ => "step() on an environment whose episode is over (or never started): call \
                      reset() first"
                    .into(),
            }));
        }
        for (i, action) in actions.iter().enumerate() {
            let steps = !self.members[i].ended;
            if let (true, Some(bad)) = (steps, action.iter().find(|a| !a.is_finite())) {
                let which = if n > 1 {
                    format!(" of environment {i}")
                } else {
                    String::new()
                };
                return Err(PyEnvError::Action(format!(
                    "action{which} {action:?} has a non-finite component {bad}; actions are \
                     [motor, steering] in [-1, 1]"
                )));
            }
        }
        let no_seeds = vec![None; n];
        let ended: Vec<bool> = self.members.iter().map(|m| m.ended).collect();
        let outcomes = self.run(
            out,
            |i| Some((!ended[i]).then_some(actions[i])),
            &no_seeds,
            None,
        )?;
        Ok(outcomes
            .into_iter()
            .map(|o| o.expect("every environment takes part in a step"))
            .collect())
    }

    /// Runs one call over the environments, in contiguous parts on the threads. `what(i)` is
    /// `None` to leave environment `i` alone, `Some(None)` to reset it, `Some(Some(a))` to step
    /// it with `a`.
    fn run(
        &mut self,
        out: ObsBuffers<'_>,
        what: impl Fn(usize) -> Option<Option<Action>>,
        seeds: &[Option<u64>],
        start: Option<Pose>,
    ) -> Result<Vec<Option<Outcome>>, PyEnvError> {
        let n = self.len();
        let (ls, lc, lo) = self.encoder.lens();
        let scans = rows(out.scan, ls, n)?;
        let charts = rows(out.chart, lc, n)?;
        let occupancies = rows(out.occupancy, lo, n)?;
        let mut jobs: Vec<Option<Job<'_>>> = Vec::with_capacity(n);
        for (i, (((member, scan), chart), occupancy)) in self
            .members
            .iter_mut()
            .zip(scans)
            .zip(charts)
            .zip(occupancies)
            .enumerate()
        {
            jobs.push(what(i).map(|action| Job {
                member,
                row: ObsRow {
                    scan,
                    chart,
                    occupancy,
                },
                action,
                seed: seeds[i],
                start,
                out: None,
            }));
        }
        let (encoder, track, autoreset) = (&self.encoder, &*self.track, self.autoreset);
        self.team.for_each_chunk(&mut jobs, |_, part| {
            for job in part.iter_mut().flatten() {
                job.out = Some(run_job(job, encoder, track, autoreset));
            }
        });
        jobs.into_iter()
            .map(|job| job.and_then(|j| j.out).transpose())
            .collect()
    }
}

/// Resets or steps one environment and writes its observation.
fn run_job(
    job: &mut Job<'_>,
    encoder: &ObsEncoder,
    track: &Track,
    autoreset: Autoreset,
) -> Result<Outcome, PyEnvError> {
    let member = &mut *job.member;
    let reset = |member: &mut Member, seed: Option<u64>, start: Option<Pose>| {
        member.ended = false;
        match start {
            Some(pose) => {
                if let Some(seed) = seed {
                    // Reseed the stream too (the noise of the first scan comes from it).
                    member.env.reset(Some(seed));
                }
                member.env.reset_to(pose)
            }
            None => member.env.reset(seed),
        }
    };
    let outcome: Outcome = match job.action {
        None => {
            let obs = reset(member, job.seed, job.start);
            let info = reset_info(track, &obs);
            encoder.encode(track, &obs, job.row.reborrow())?;
            Outcome {
                reward: 0.0,
                terminated: false,
                truncated: false,
                info,
                final_obs: None,
                was_reset: true,
            }
        }
        Some(action) => {
            let step = member.env.step(action)?;
            let done = step.done();
            member.ended = done;
            if done && autoreset == Autoreset::SameStep {
                let obs = reset(member, None, None);
                let info = reset_info(track, &obs);
                encoder.encode(track, &obs, job.row.reborrow())?;
                Outcome {
                    reward: step.reward,
                    terminated: step.terminated,
                    truncated: step.truncated,
                    info,
                    final_obs: Some((step.obs, step.info)),
                    was_reset: false,
                }
            } else {
                encoder.encode(track, &step.obs, job.row.reborrow())?;
                Outcome {
                    reward: step.reward,
                    terminated: step.terminated,
                    truncated: step.truncated,
                    info: step.info,
                    final_obs: None,
                    was_reset: false,
                }
            }
        }
    };
    member.pose = outcome.info.pose;
    Ok(outcome)
}

#[cfg(test)]
#[path = "batch_tests.rs"]
mod tests;
