//! The training batch: sequences sampled from the replay and encoded for the world model.

use nn::Tensor;
use rand::Rng;

use super::Agent;
use crate::replay::Replay;
use crate::world_model::Batch;
use crate::AgentError;

impl Agent {
    /// A batch of `train.batch` sequences of `train.length` steps from `replay`, drawn as
    /// `train.sampling` says, rewards scaled by `train.reward_scale`.
    ///
    /// # Errors
    /// [`AgentError::Replay`] when the replay has no episode that can be drawn.
    pub fn sample_batch(&self, replay: &Replay, rng: &mut impl Rng) -> Result<Batch, AgentError> {
        let t = &self.config.train;
        let (b, t_len) = (t.batch, t.length);
        let seqs = replay.sample(b, t_len, t.sampling, rng)?;
        let (li, lt) = (
            self.codec.input_frame().len(),
            self.codec.target_frame().len(),
        );
        let n_rays = replay.n_rays();
        let rows = t_len * b;
        let (mut input, mut target) = (vec![0.0; rows * li], vec![0.0; rows * lt]);
        let (mut actions, mut rewards, mut discounts) =
            (vec![0.0; rows * 2], vec![0.0; rows], vec![0.0; rows]);
        let (mut absorbing, mut returns_to_go) = (vec![false; rows], vec![0.0; rows]);
        let mut scan = vec![0.0; n_rays];
        for (j, s) in seqs.iter().enumerate() {
            let e = &replay.episodes()[s.episode];
            let to_go = e.returns_to_go(t.gamma);
            for step in 0..t_len {
                let row = step * b + j;
                let (k, past_end) = e.step_or_absorbing(s.start + step);
                e.scan(k, n_rays, &mut scan);
                self.codec
                    .input(&scan, &mut input[row * li..(row + 1) * li])?;
                self.codec
                    .target(&scan, e.pose(k), &mut target[row * lt..(row + 1) * lt])?;
                absorbing[row] = past_end;
                if !past_end {
                    actions[row * 2..row * 2 + 2].copy_from_slice(&e.actions[k]);
                    rewards[row] = e.rewards[k] * t.reward_scale;
                    discounts[row] = e.discounts[k];
                    returns_to_go[row] = to_go[k];
                }
            }
        }
        Ok(Batch {
            length: t_len,
            batch: b,
            input: Tensor::from_vec(input, [rows, li]),
            target: Tensor::from_vec(target, [rows, lt]),
            actions: Tensor::from_vec(actions, [t_len, b, 2]),
            rewards: Tensor::from_vec(rewards, [rows, 1]),
            discounts: Tensor::from_vec(discounts, [rows, 1]),
            absorbing,
            returns_to_go,
        })
    }
}
