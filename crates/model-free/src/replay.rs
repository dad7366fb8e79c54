//! The off-policy learners' memory: a ring buffer of n-step transitions
//! `(o_t, a_t, R_t = Σ_{k<n} γ^k r_{t+k}, d_t, o_{t+n})`, where `d_t` is `γ^n` for a bootstrapped
//! transition, `γ^k` for one cut short by a time limit after k rewards, and 0 after a wall hit.

use std::collections::VecDeque;
use std::io::Read;
use std::path::Path;

use nn::Tensor;
use rand::Rng;

use crate::collect::Transition;
use crate::MfError;

const MAGIC: &[u8; 8] = b"MFREPLY1";

/// A sampled batch.
#[derive(Clone, Debug)]
pub struct Batch {
    /// `[B, d]`.
    pub obs: Tensor,
    /// `[B, 2]`.
    pub actions: Tensor,
    /// `[B]`: n-step discounted reward sums.
    pub rewards: Tensor,
    /// `[B]`: the discount of the bootstrap, `γ^k` or 0.
    pub discounts: Tensor,
    /// `[B, d]`: the observation to bootstrap from.
    pub next_obs: Tensor,
}

/// A ring buffer of transitions.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    dim: usize,
    capacity: usize,
    head: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    discounts: Vec<f32>,
    next_obs: Vec<f32>,
}

impl Replay {
    /// An empty buffer of `capacity` transitions of `dim`-long observations.
    pub fn new(dim: usize, capacity: usize) -> Self {
        Self {
            dim,
            capacity,
            head: 0,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            discounts: Vec::new(),
            next_obs: Vec::new(),
        }
    }

    /// Length of an observation.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Slots.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Every observation held, `[len, d]` row-major (slot order, not time order).
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// Every action held, `[len, 2]`, in the order of [`Replay::obs`].
    pub fn actions(&self) -> &[f32] {
        &self.actions
    }

    /// Every reward sum held, in the order of [`Replay::obs`].
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Every next observation held, `[len, d]`, in the order of [`Replay::obs`].
    pub fn next_obs(&self) -> &[f32] {
        &self.next_obs
    }

    /// Changes the capacity to `capacity` (at least 1), keeping the newest transitions that fit,
    /// oldest first.
    pub fn resize(&mut self, capacity: usize) {
        let capacity = capacity.max(1);
        let len = self.len();
        // Slots oldest first: a full ring starts at its head.
        let oldest = if len < self.capacity { 0 } else { self.head };
        let order: Vec<usize> = (0..len).map(|k| (oldest + k) % len.max(1)).collect();
        let mut next = Replay::new(self.dim, capacity);
        let (d, keep) = (self.dim, len.min(capacity));
        for &i in &order[len - keep..] {
            let a = [self.actions[2 * i], self.actions[2 * i + 1]];
            next.push(
                &self.obs[i * d..(i + 1) * d],
                a,
                self.rewards[i],
                self.discounts[i],
                &self.next_obs[i * d..(i + 1) * d],
            );
        }
        *self = next;
    }

    /// Adds one transition, replacing the oldest when full.
    pub fn push(
        &mut self,
        obs: &[f32],
        action: [f32; 2],
        reward: f32,
        discount: f32,
        next: &[f32],
    ) {
        let d = self.dim;
        if self.len() < self.capacity {
            self.obs.extend_from_slice(obs);
            self.actions.extend_from_slice(&action);
            self.rewards.push(reward);
            self.discounts.push(discount);
            self.next_obs.extend_from_slice(next);
        } else {
            let i = self.head;
            self.obs[i * d..(i + 1) * d].copy_from_slice(obs);
            self.actions[2 * i..2 * i + 2].copy_from_slice(&action);
            self.rewards[i] = reward;
            self.discounts[i] = discount;
            self.next_obs[i * d..(i + 1) * d].copy_from_slice(next);
        }
        self.head = (self.head + 1) % self.capacity;
    }

    /// `batch` transitions drawn uniformly with replacement.
    ///
    /// # Panics
    /// If the buffer is empty.
    pub fn sample(&self, batch: usize, rng: &mut impl Rng) -> Batch {
        assert!(!self.is_empty(), "sampling an empty replay buffer");
        let d = self.dim;
        let idx: Vec<usize> = (0..batch)
            .map(|_| rng.random_range(0..self.len()))
            .collect();
        let rows = |src: &[f32], w: usize| -> Vec<f32> {
            idx.iter()
                .flat_map(|&i| src[i * w..(i + 1) * w].iter().copied())
                .collect()
        };
        Batch {
            obs: Tensor::from_vec(rows(&self.obs, d), [batch, d]),
            actions: Tensor::from_vec(rows(&self.actions, 2), [batch, 2]),
            rewards: Tensor::from_vec(rows(&self.rewards, 1), [batch]),
            discounts: Tensor::from_vec(rows(&self.discounts, 1), [batch]),
            next_obs: Tensor::from_vec(rows(&self.next_obs, d), [batch, d]),
        }
    }

    /// Writes the buffer to `path` atomically.
    ///
    /// # Errors
    /// [`MfError::Nn`] (the atomic write) naming the file.
    pub fn save(&self, path: &Path) -> Result<(), MfError> {
        let mut bytes = Vec::with_capacity(40 + 4 * (self.obs.len() * 2 + self.len() * 4));
        bytes.extend_from_slice(MAGIC);
        for v in [self.dim, self.capacity, self.head, self.len()] {
            bytes.extend_from_slice(&(v as u64).to_le_bytes());
        }
        for part in [
            &self.obs,
            &self.actions,
            &self.rewards,
            &self.discounts,
            &self.next_obs,
        ] {
            for v in part.iter() {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        nn::checkpoint::write_atomic(path, &bytes)?;
        Ok(())
    }

    /// Reads a buffer written by [`Replay::save`], checking it holds `dim`-long observations
    /// and `capacity` slots.
    ///
    /// # Errors
    /// [`MfError::Io`] or [`MfError::Checkpoint`] naming the file and what is wrong.
    pub fn load(path: &Path, dim: usize, capacity: usize) -> Result<Self, MfError> {
        let bad = |why: String| MfError::Checkpoint(format!("{}: {why}", path.display()));
        let mut file = std::fs::File::open(path).map_err(MfError::io(path))?;
        let mut head = [0u8; 40];
        file.read_exact(&mut head)
            .map_err(|_| bad("too short for a replay header".into()))?;
        if &head[..8] != MAGIC {
            return Err(bad("not a replay file".into()));
        }
        let word = |k: usize| u64::from_le_bytes(head[8 + 8 * k..16 + 8 * k].try_into().unwrap());
        let (d, cap, h, len) = (word(0), word(1), word(2), word(3));
        if d != dim as u64 || cap != capacity as u64 {
            return Err(bad(format!(
                "holds {d}-long observations in {cap} slots, the config asks for {dim} and {capacity}"
            )));
        }
        if len > cap || (len > 0 && h >= cap) {
            return Err(bad(format!("{len} transitions, head {h}, in {cap} slots")));
        }
        let len = len as usize;
        let floats = len
            .checked_mul(2 * dim + 4)
            .ok_or_else(|| bad("size overflows".into()))?;
        let mut body = Vec::new();
        file.read_to_end(&mut body).map_err(MfError::io(path))?;
        if body.len() != 4 * floats {
            return Err(bad(format!(
                "{} bytes of transitions, expected {}",
                body.len(),
                4 * floats
            )));
        }
        let mut values = body
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()));
        let mut take = |n: usize| values.by_ref().take(n).collect::<Vec<f32>>();
        Ok(Self {
            dim,
            capacity,
            head: h as usize,
            obs: take(len * dim),
            actions: take(len * 2),
            rewards: take(len),
            discounts: take(len),
            next_obs: take(len * dim),
        })
    }
}

/// A step waiting for its n-step window: observation, action, reward.
type Pending = (Vec<f32>, [f32; 2], f32);

/// Turns each environment's stream of one-step transitions into n-step transitions.
#[derive(Clone, Debug)]
pub struct NStep {
    n: usize,
    gamma: f32,
    pending: Vec<VecDeque<Pending>>,
}

impl NStep {
    /// An adder for `envs` environments.
    pub fn new(envs: usize, n: usize, gamma: f32) -> Self {
        Self {
            n: n.max(1),
            gamma,
            pending: vec![VecDeque::new(); envs],
        }
    }

    /// Forgets unfinished transitions (every environment starts a new episode).
    pub fn clear(&mut self) {
        self.pending.iter_mut().for_each(VecDeque::clear);
    }

    /// Adds one step of every environment, writing the transitions it completes to `replay`.
    pub fn add(&mut self, t: &Transition, replay: &mut Replay) {
        let d = t.obs.dims()[1];
        for (i, queue) in self.pending.iter_mut().enumerate() {
            let obs = &t.obs.data()[i * d..(i + 1) * d];
            let next = &t.next_obs.data()[i * d..(i + 1) * d];
            queue.push_back((obs.to_vec(), t.actions[i], t.rewards[i]));
            let done = t.terminated[i] || t.truncated[i];
            if queue.len() < self.n && !done {
                continue;
            }
            // Emit the oldest (a full window), or every pending one at an episode's end.
            let emit = if done { queue.len() } else { 1 };
            for _ in 0..emit {
                let mut ret = 0.0;
                let mut discount = 1.0;
                for (_, _, r) in queue.iter() {
                    ret += discount * r;
                    discount *= self.gamma;
                }
                if t.terminated[i] {
                    discount = 0.0;
                }
                let (o, a, _) = queue.pop_front().expect("non-empty");
                replay.push(&o, a, ret, discount, next);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn step(o: f32, r: f32, terminated: bool, truncated: bool) -> Transition {
        Transition {
            obs: Tensor::from_vec(vec![o], [1, 1]),
            actions: vec![[o, 0.0]],
            rewards: vec![r],
            terminated: vec![terminated],
            truncated: vec![truncated],
            next_obs: Tensor::from_vec(vec![o + 1.0], [1, 1]),
        }
    }

    #[test]
    fn n_step_sums_discount_and_cut_at_episode_ends() {
        let mut replay = Replay::new(1, 100);
        let mut adder = NStep::new(1, 3, 0.5);
        for (o, r) in [(0.0, 1.0), (1.0, 2.0), (2.0, 4.0), (3.0, 8.0)] {
            adder.add(&step(o, r, false, false), &mut replay);
        }
        // Two full windows: from o0 (1 + 1 + 1) and from o1 (2 + 2 + 2), bootstrapped by γ³.
        assert_eq!(replay.rewards, vec![3.0, 6.0]);
        assert_eq!(replay.discounts, vec![0.125, 0.125]);
        assert_eq!(replay.next_obs, vec![3.0, 4.0]);
        adder.add(&step(4.0, 16.0, true, false), &mut replay);
        // The crash flushes the three pending starts with discount 0.
        assert_eq!(replay.rewards[2..], [4.0 + 4.0 + 4.0, 8.0 + 8.0, 16.0]);
        assert_eq!(replay.discounts[2..], [0.0, 0.0, 0.0]);
        adder.add(&step(10.0, 1.0, false, false), &mut replay);
        adder.add(&step(11.0, 1.0, false, true), &mut replay);
        // A time limit flushes with γ^k and bootstraps from the last observation.
        assert_eq!(replay.rewards[5..], [1.5, 1.0]);
        assert_eq!(replay.discounts[5..], [0.25, 0.5]);
        assert_eq!(replay.next_obs[5..], [12.0, 12.0]);
    }

    #[test]
    fn a_resized_buffer_keeps_its_newest_transitions() {
        let mut replay = Replay::new(1, 4);
        for i in 0..6 {
            replay.push(&[i as f32], [0.0, 0.0], i as f32, 1.0, &[0.0]);
        }
        // Slots hold 4 5 2 3; the newest three, oldest first, are 3 4 5.
        replay.resize(3);
        assert_eq!(
            (replay.capacity(), replay.rewards()),
            (3, &[3.0, 4.0, 5.0][..])
        );
        replay.resize(5);
        replay.push(&[6.0], [0.0, 0.0], 6.0, 1.0, &[0.0]);
        assert_eq!(replay.rewards(), &[3.0, 4.0, 5.0, 6.0]);
        assert_eq!(replay.obs(), &[3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn a_saved_buffer_loads_back_and_a_mismatched_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("mf-replay-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("replay.bin");
        let mut replay = Replay::new(2, 3);
        for i in 0..5 {
            let v = i as f32;
            replay.push(&[v, -v], [v, 0.5], v, 0.99, &[v + 1.0, 0.0]);
        }
        replay.save(&path).unwrap();
        let back = Replay::load(&path, 2, 3).unwrap();
        assert_eq!(back, replay);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let b = back.sample(4, &mut rng);
        assert_eq!(b.obs.dims(), &[4, 2]);
        let e = Replay::load(&path, 3, 3).unwrap_err().to_string();
        assert!(e.contains("replay.bin") && e.contains("config asks"), "{e}");
        std::fs::write(&path, b"MFREPLY1short").unwrap();
        assert!(Replay::load(&path, 2, 3).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
