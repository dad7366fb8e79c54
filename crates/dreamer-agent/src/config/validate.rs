//! [`DreamerConfig::validate`]: every value checked once, the first bad one named.

use super::{non_finite_key, DreamerConfig};
use crate::AgentError;

impl DreamerConfig {
    /// Checks the values, naming the first bad one.
    ///
    /// # Errors
    /// [`AgentError::Config`].
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |key: &str, why: &str| Err(AgentError::Config(format!("{key}: {why}")));
        let (m, t, s) = (&self.model, &self.train, &self.schedule);
        let table = toml::Table::try_from(self).expect("a config always serialises");
        if let Some(key) = non_finite_key(&table, "") {
            return bad(&key, "must be a finite number");
        }
        self.env
            .validate()
            .map_err(|e| AgentError::Config(format!("env: {e}")))?;
        self.rssm
            .validate()
            .map_err(|e| AgentError::Config(format!("rssm: {}", e.0)))?;
        if m.image_size != 64 {
            return bad(
                "model.image_size",
                "only 64 is supported (DreamerV1's conv stacks)",
            );
        }
        for (key, v) in [
            ("model.cnn_depth", m.cnn_depth),
            ("model.occupancy_depth", m.occupancy_depth),
            ("model.units", m.units),
            ("train.batch", t.batch),
            ("train.horizon", t.horizon),
            ("schedule.eval_episodes", s.eval_episodes),
            ("schedule.keep_checkpoints", s.keep_checkpoints),
        ] {
            if v == 0 {
                return bad(key, "must be at least 1");
            }
        }
        if t.length < 2 {
            return bad("train.length", "must be at least 2");
        }
        if t.train_every == 0 || s.eval_every == 0 || s.checkpoint_every == 0 {
            return bad("train.train_every / schedule.*_every", "must be at least 1");
        }
        for (key, v) in [
            ("train.model_lr", t.model_lr),
            ("train.actor_lr", t.actor_lr),
            ("train.value_lr", t.value_lr),
            ("train.adam_eps", t.adam_eps),
            ("train.grad_clip", t.grad_clip),
            (
                "train.model_adam_eps",
                t.model_adam_eps.unwrap_or(t.adam_eps),
            ),
            (
                "train.model_grad_clip",
                t.model_grad_clip.unwrap_or(t.grad_clip),
            ),
            ("train.reward_scale", t.reward_scale),
            ("model.actor_init_std", m.actor_init_std),
            ("model.actor_mean_scale", m.actor_mean_scale),
            ("train.return_norm_limit", t.return_norm_limit),
            ("heads.bin_range", self.heads.bin_range),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "must be a positive number");
            }
        }
        let [lo, hi] = m.motor_range;
        if !(-1.0 <= lo && lo < hi && hi <= 1.0) {
            return bad(
                "model.motor_range",
                "must be [lo, hi] with -1 <= lo < hi <= 1",
            );
        }
        if !(0.0..=1.0).contains(&t.gamma) || !(0.0..=1.0).contains(&t.lambda) {
            return bad("train.gamma / train.lambda", "must be in [0, 1]");
        }
        if !(t.expl_noise.is_finite() && t.expl_noise >= 0.0) {
            return bad("train.expl_noise", "must be a non-negative number");
        }
        for (key, v) in [
            ("train.actor_entropy", t.actor_entropy),
            ("train.actor_mean_reg", t.actor_mean_reg),
            ("train.slow_value_reg", t.slow_value_reg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, "must be a non-negative number");
            }
        }
        if !(t.slow_value_fraction > 0.0 && t.slow_value_fraction <= 1.0) {
            return bad("train.slow_value_fraction", "must be in (0, 1]");
        }
        if t.slow_value_every == 0 && (t.slow_value_reg > 0.0 || !t.slow_value_bootstrap) {
            return bad(
                "train.slow_value_reg / train.slow_value_bootstrap",
                "need a slow critic (train.slow_value_every > 0)",
            );
        }
        if !(t.return_norm_decay >= 0.0 && t.return_norm_decay < 1.0) {
            return bad("train.return_norm_decay", "must be in [0, 1)");
        }
        if self.heads.bins < 2 {
            return bad("heads.bins", "must be at least 2");
        }
        if s.eval_actions.is_empty() {
            return bad("schedule.eval_actions", "must name at least one mode");
        }
        if m.actor_dist == crate::ActorDist::BoundedNormal
            && !(m.actor_min_std > 0.0 && m.actor_min_std < m.actor_max_std)
        {
            return bad(
                "model.actor_min_std / model.actor_max_std",
                "the bounded Normal needs 0 < min < max (the release: 0.1 and 1)",
            );
        }
        if t.replay_capacity < t.length as u64 {
            return bad("train.replay_capacity", "must hold at least one sequence");
        }
        Ok(())
    }
}
