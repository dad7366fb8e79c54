//! The off-policy learners' shared half of an iteration: random actions until learning starts,
//! n-step transitions into the replay, and how many updates each environment step earns.
//!
//! An algorithm file reads, per iteration:
//! ```text
//! actions = if exp.learning(steps) { policy sample } else { uniform random }
//! updates = exp.add(&collector.step(actions)?, collector.steps())
//! for _ in 0..updates { batch = exp.sample(rng); update(batch) }
//! ```

use std::path::Path;

use rand::Rng;
use serde::{Deserialize, Serialize};

use eval::RngState;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{load_json, save_json};
use crate::collect::Transition;
use crate::replay::{Batch, NStep, Replay};
use crate::MfError;
use run::Learner;

/// Replay, n-step adder and update schedule of an off-policy learner.
#[derive(Clone, Debug)]
pub struct Experience {
    replay: Replay,
    adder: NStep,
    updates_per_step: f64,
    credit: f64,
    start: u64,
    batch: usize,
}

/// What a checkpoint keeps besides the replay.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Schedule {
    credit: f64,
}

/// The settings of an [`Experience`].
#[derive(Clone, Copy, Debug)]
pub struct ExperienceParams {
    /// Input length.
    pub dim: usize,
    /// Environments.
    pub envs: usize,
    /// Replay capacity.
    pub capacity: usize,
    /// n of the n-step returns (1: one-step transitions).
    pub n_step: usize,
    /// Discount.
    pub gamma: f32,
    /// Agent steps of random actions, and the replay size, before learning starts.
    pub start: u64,
    /// Updates per agent step (fractions accumulate).
    pub updates_per_step: f32,
    /// Batch size.
    pub batch: usize,
}

impl Experience {
    /// An empty memory.
    pub fn new(p: ExperienceParams) -> Self {
        Self {
            replay: Replay::new(p.dim, p.capacity),
            adder: NStep::new(p.envs, p.n_step, p.gamma),
            updates_per_step: f64::from(p.updates_per_step),
            credit: 0.0,
            start: p.start,
            batch: p.batch,
        }
    }

    /// Whether learning has started after `steps` agent steps (and the policy should act).
    pub fn learning(&self, steps: u64) -> bool {
        steps >= self.start && self.replay.len() >= self.batch.min(self.start.max(1) as usize)
    }

    /// Uniform random actions in `[-1, 1]²` for `n` environments.
    pub fn random_actions(n: usize, rng: &mut impl Rng) -> Vec<[f32; 2]> {
        (0..n)
            .map(|_| [rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)])
            .collect()
    }

    /// Stores one step of every environment, and returns the updates it earns now that the
    /// collector has taken `steps` agent steps (none before learning starts).
    pub fn add(&mut self, t: &Transition, steps: u64) -> usize {
        self.adder.add(t, &mut self.replay);
        if !self.learning(steps) {
            return 0;
        }
        self.credit += self.updates_per_step * t.rewards.len() as f64;
        let due = self.credit.floor();
        self.credit -= due;
        due as usize
    }

    /// The batch size.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// A batch from the replay.
    pub fn sample(&self, rng: &mut impl Rng) -> Batch {
        self.replay.sample(self.batch, rng)
    }

    /// The replay.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// Drops the unfinished n-step windows (every environment starts a new episode).
    pub fn on_reset(&mut self) {
        self.adder.clear();
    }

    /// Writes `replay.bin` and `experience.json` into `dir`.
    ///
    /// # Errors
    /// I/O errors naming the file.
    pub fn save(&self, dir: &Path) -> Result<(), MfError> {
        self.replay.save(&dir.join("replay.bin"))?;
        save_json(
            dir,
            "experience.json",
            &Schedule {
                credit: self.credit,
            },
        )
    }

    /// Reads what [`Experience::save`] wrote.
    ///
    /// # Errors
    /// [`MfError::Checkpoint`] or I/O errors naming the file.
    pub fn load(&mut self, dir: &Path) -> Result<(), MfError> {
        let (d, cap) = (self.replay.dim(), self.replay.capacity());
        self.replay = Replay::load(&dir.join("replay.bin"), d, cap)?;
        self.credit = load_json::<Schedule>(dir, "experience.json")?.credit;
        self.adder.clear();
        Ok(())
    }
}

/// What an off-policy learner keeps beside its weights and replay: its generator and its
/// update count (the delayed-actor and target-copy schedules follow it).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct LearnerState {
    rng: RngState,
    updates: u64,
}

/// Writes an off-policy learner into a checkpoint folder: weights and optimisers
/// ([`Learner`]), the replay, the generator and the update count.
///
/// # Errors
/// I/O errors naming the file.
pub fn save_learner(
    dir: &Path,
    learner: &impl Learner,
    exp: &Experience,
    rng: &ChaCha8Rng,
    updates: u64,
) -> Result<(), MfError> {
    learner.save_weights(dir)?;
    exp.save(dir)?;
    let state = LearnerState {
        rng: RngState::of(rng),
        updates,
    };
    save_json(dir, "learner.json", &state)
}

/// Reads the weights and optimisers [`save_learner`] wrote into `learner`, returning the
/// generator and the update count (the caller reads its replay with [`Experience::load`]).
///
/// # Errors
/// [`MfError::Checkpoint`] or I/O errors naming the file.
pub fn load_learner(dir: &Path, learner: &mut impl Learner) -> Result<(ChaCha8Rng, u64), MfError> {
    learner.load_weights(dir, true)?;
    let s: LearnerState = load_json(dir, "learner.json")?;
    Ok((s.rng.restore().map_err(MfError::Checkpoint)?, s.updates))
}
