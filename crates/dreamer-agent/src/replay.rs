//! The replay: whole episodes stored compactly, sampled as fixed-length sequences.
//!
//! A step keeps its scan as u16 millimetres (2 bytes a ray; 15 m fits with 1 mm steps), the pose,
//! the action that led to it (DreamerV1 stores `a_{t−1}` with `o_t`; zeros at the first step),
//! the reward received on arriving and the discount flag (0 on a terminal step). Sequences never
//! cross an episode boundary. Two ways to draw them ([`Sampling`]):
//!
//! - `uniform`: every window of every episode equally likely. An episode shorter than the window
//!   is never drawn and a crash appears only in its episode's last window, so early crashes are
//!   invisible to the world model.
//! - `balanced` (racing_dreamer's `balance`): an episode with weight `max(len, T)`, the start drawn
//!   over the whole episode and clamped to its last window (`min(U{0..len}, len − T)`), so every
//!   episode's end is drawn `T` times as often as another window; a terminal episode shorter than
//!   `T` is drawn from its first step and padded past its end with absorbing steps (the crash
//!   observation again, action 0, reward 0, discount 0; [`Episode::step_or_absorbing`]).

use racing_sim::Pose;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::AgentError;

mod file;

/// One stored episode (possibly still being collected).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Episode {
    /// Scans, `len · n_rays` millimetres.
    pub scans: Vec<u16>,
    /// Poses `[x, y, yaw]`.
    pub poses: Vec<[f32; 3]>,
    /// The action that led to each step.
    pub actions: Vec<[f32; 2]>,
    /// The reward received on arriving at each step.
    pub rewards: Vec<f32>,
    /// 0 where the step is terminal, else 1.
    pub discounts: Vec<f32>,
}

impl Episode {
    /// Steps stored.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether no step is stored.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Appends a step.
    pub fn push(
        &mut self,
        scan: &[f32],
        pose: Pose,
        action: [f32; 2],
        reward: f32,
        terminal: bool,
    ) {
        self.scans.extend(
            scan.iter()
                .map(|&r| (r.max(0.0) * 1000.0).round().min(u16::MAX as f32) as u16),
        );
        self.poses.push([pose.x, pose.y, pose.yaw]);
        self.actions.push(action);
        self.rewards.push(reward);
        self.discounts.push(if terminal { 0.0 } else { 1.0 });
    }

    /// The scan of step `t` in metres, into `out`.
    pub fn scan(&self, t: usize, n_rays: usize, out: &mut [f32]) {
        for (o, &mm) in out
            .iter_mut()
            .zip(&self.scans[t * n_rays..(t + 1) * n_rays])
        {
            *o = mm as f32 / 1000.0;
        }
    }

    /// The pose of step `t`.
    pub fn pose(&self, t: usize) -> Pose {
        let [x, y, yaw] = self.poses[t];
        Pose { x, y, yaw }
    }

    /// Whether the last stored step is terminal (a crash), not a time limit.
    pub fn is_terminal(&self) -> bool {
        self.discounts.last() == Some(&0.0)
    }

    /// The stored step that stands for step `t` and whether `t` lies past a terminal end: steps
    /// past the end of a terminal episode are absorbing (the last observation again, action 0,
    /// reward 0, discount 0).
    ///
    /// # Panics
    /// If the episode is empty.
    pub fn step_or_absorbing(&self, t: usize) -> (usize, bool) {
        let last = self.len() - 1;
        (t.min(last), t > last)
    }

    /// `G_t = Σ_{j>t} γ^{j−t−1}·r_j`, the discounted return that followed each step up to the
    /// episode's end (what an imagined return from step `t` estimates).
    pub fn returns_to_go(&self, gamma: f32) -> Vec<f32> {
        let mut out = vec![0.0; self.len()];
        let mut g = 0.0;
        for t in (0..self.len()).rev() {
            out[t] = g;
            g = self.rewards[t] + gamma * g;
        }
        out
    }
}

/// Finished episodes, bounded in steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    n_rays: usize,
    capacity: u64,
    episodes: Vec<Episode>,
    steps: u64,
}

/// How sequences are drawn from the replay (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Every window of every episode equally likely (episodes shorter than `T` never drawn).
    Uniform,
    /// Episode ends pinned, short terminal episodes padded with absorbing steps.
    #[default]
    Balanced,
}

/// Where a sampled sequence starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeqIndex {
    /// Episode index.
    pub episode: usize,
    /// First step.
    pub start: usize,
}

impl Replay {
    /// An empty replay for scans of `n_rays` holding at most `capacity` steps.
    pub fn new(n_rays: usize, capacity: u64) -> Self {
        Replay {
            n_rays,
            capacity,
            episodes: Vec::new(),
            steps: 0,
        }
    }

    /// Rays per scan.
    pub fn n_rays(&self) -> usize {
        self.n_rays
    }

    /// The most steps kept.
    pub fn capacity(&self) -> u64 {
        self.capacity
    }

    /// Steps stored.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The stored episodes, oldest first.
    pub fn episodes(&self) -> &[Episode] {
        &self.episodes
    }

    /// Adds a finished episode, dropping the oldest ones past the capacity.
    pub fn add(&mut self, episode: Episode) {
        self.steps += episode.len() as u64;
        self.episodes.push(episode);
        while self.steps > self.capacity && self.episodes.len() > 1 {
            let old = self.episodes.remove(0);
            self.steps -= old.len() as u64;
        }
    }

    /// Windows of `length` steps available.
    pub fn windows(&self, length: usize) -> u64 {
        self.episodes
            .iter()
            .map(|e| (e.len() + 1).saturating_sub(length) as u64)
            .sum()
    }

    /// An episode's weight: its windows (`uniform`), or `max(len, T)` where it can be drawn at
    /// all (`balanced`: long enough, or terminal and padded).
    fn weight(e: &Episode, length: usize, sampling: Sampling) -> u64 {
        match sampling {
            Sampling::Uniform => (e.len() + 1).saturating_sub(length) as u64,
            Sampling::Balanced if e.len() >= length || (e.is_terminal() && e.len() > 1) => {
                e.len().max(length) as u64
            }
            Sampling::Balanced => 0,
        }
    }

    /// `n` sequence starts of `length` steps, drawn as `sampling` says (module docs). A start
    /// may leave fewer than `length` stored steps only for a short terminal episode
    /// (`balanced`), whose remaining steps are absorbing.
    ///
    /// # Errors
    /// [`AgentError::Replay`] when no episode can be drawn.
    pub fn sample(
        &self,
        n: usize,
        length: usize,
        sampling: Sampling,
        rng: &mut impl Rng,
    ) -> Result<Vec<SeqIndex>, AgentError> {
        let weights: Vec<u64> = self
            .episodes
            .iter()
            .map(|e| Self::weight(e, length, sampling))
            .collect();
        let total: u64 = weights.iter().sum();
        if total == 0 {
            return Err(AgentError::Replay(format!(
                "no stored episode has {length} steps ({} episodes, {} steps)",
                self.episodes.len(),
                self.steps
            )));
        }
        Ok((0..n)
            .map(|_| {
                let mut k = rng.random_range(0..total);
                for (i, &w) in weights.iter().enumerate() {
                    if k < w {
                        let len = self.episodes[i].len();
                        let start = match sampling {
                            Sampling::Uniform => k as usize,
                            // `k` is uniform over max(len, T): the start over the whole
                            // episode, clamped to its last window.
                            Sampling::Balanced => (k as usize).min(len.saturating_sub(length)),
                        };
                        return SeqIndex { episode: i, start };
                    }
                    k -= w;
                }
                unreachable!("k < total")
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn episode(len: usize, n_rays: usize, tag: f32) -> Episode {
        let mut e = Episode::default();
        for t in 0..len {
            let scan: Vec<f32> = (0..n_rays).map(|i| 0.5 + i as f32 * 0.25 + tag).collect();
            let pose = Pose {
                x: t as f32,
                y: tag,
                yaw: 0.1,
            };
            e.push(&scan, pose, [tag, -tag], t as f32, t + 1 == len);
        }
        e
    }

    #[test]
    fn scans_round_trip_to_the_millimetre() {
        let e = episode(3, 4, 1.0);
        let mut out = [0.0; 4];
        e.scan(2, 4, &mut out);
        assert_eq!(out, [1.5, 1.75, 2.0, 2.25]);
        assert_eq!(e.discounts, vec![1.0, 1.0, 0.0]);
    }

    #[test]
    fn capacity_drops_oldest_episodes() {
        let mut r = Replay::new(2, 25);
        for k in 0..4 {
            r.add(episode(10, 2, k as f32));
        }
        assert_eq!(r.steps(), 20);
        assert_eq!(r.episodes()[0].poses[0][1], 2.0);
    }

    #[test]
    fn sampling_is_uniform_over_windows_and_stays_inside_episodes() {
        let mut r = Replay::new(1, 1000);
        r.add(episode(4, 1, 0.0)); // 2 windows of 3
        r.add(episode(2, 1, 1.0)); // too short
        r.add(episode(9, 1, 2.0)); // 7 windows
        assert_eq!(r.windows(3), 9);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let idx = r.sample(9000, 3, Sampling::Uniform, &mut rng).unwrap();
        let first = idx.iter().filter(|i| i.episode == 0).count();
        assert!(idx.iter().all(|i| i.episode != 1));
        assert!(idx
            .iter()
            .all(|i| i.start + 3 <= r.episodes()[i.episode].len()));
        assert!((first as f32 - 2000.0).abs() < 200.0, "{first}");
        assert!(Replay::new(1, 10)
            .sample(1, 3, Sampling::Uniform, &mut rng)
            .is_err());
    }

    /// Regression: with uniform windows an episode shorter than `T` (every early crash) was
    /// never drawn, and a terminal step only in its episode's last window.
    #[test]
    fn balanced_sampling_draws_short_crashes_and_pins_episode_ends() {
        let mut r = Replay::new(1, 10_000);
        r.add(episode(10, 1, 0.0)); // a crash shorter than T = 32
        r.add(episode(320, 1, 1.0));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let n = 20_000;
        let uniform = r.sample(n, 32, Sampling::Uniform, &mut rng).unwrap();
        assert!(uniform.iter().all(|i| i.episode == 1));
        let ends = |idx: &[SeqIndex]| idx.iter().filter(|i| i.start == 320 - 32).count();
        let balanced = r.sample(n, 32, Sampling::Balanced, &mut rng).unwrap();
        // Weights 32 : 320, so the short crash is drawn 1/11 of the time, from its first step.
        let short: Vec<_> = balanced.iter().filter(|i| i.episode == 0).collect();
        assert!(
            (short.len() as f32 - n as f32 / 11.0).abs() < 300.0,
            "{}",
            short.len()
        );
        assert!(short.iter().all(|i| i.start == 0));
        // The long episode's end: 32 of its 320 weight units (vs 1 of 289 windows uniformly).
        let want = n as f32 * 10.0 / 11.0 * 32.0 / 320.0;
        assert!(
            (ends(&balanced) as f32 - want).abs() < 150.0,
            "{}",
            ends(&balanced)
        );
        assert!(ends(&uniform) < 200, "{}", ends(&uniform));
        // A short episode that was cut (not a crash) has no absorbing end: never drawn.
        let mut cut = episode(10, 1, 2.0);
        cut.discounts[9] = 1.0;
        let mut r2 = Replay::new(1, 100);
        r2.add(cut);
        assert!(r2.sample(1, 32, Sampling::Balanced, &mut rng).is_err());
    }

    #[test]
    fn absorbing_steps_and_returns_to_go() {
        let e = episode(3, 1, 0.0); // rewards 0, 1, 2; terminal at 2
        assert_eq!(e.step_or_absorbing(1), (1, false));
        assert_eq!(e.step_or_absorbing(5), (2, true));
        let g = e.returns_to_go(0.5);
        assert_eq!(g, vec![1.0 + 0.5 * 2.0, 2.0, 0.0]);
    }

    #[test]
    fn save_and_load_give_the_same_replay() {
        let mut r = Replay::new(3, 100);
        r.add(episode(5, 3, 0.5));
        r.add(episode(7, 3, 1.5));
        let mut bytes = Vec::new();
        r.write(&mut bytes).unwrap();
        assert_eq!(Replay::read(&mut bytes.as_slice()).unwrap(), r);
        let e = Replay::read(&mut &bytes[..bytes.len() - 3]).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let e = Replay::read(&mut &b"NOTAREPLAYFILE.."[..]).unwrap_err();
        assert!(e.to_string().contains("magic"), "{e}");
    }
}
