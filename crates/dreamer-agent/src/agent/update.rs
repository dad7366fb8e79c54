//! One training step: the world model, then the actor and the value in imagination, each with
//! its optimiser, and the named losses of the step.

use nn::optim::clip_grad_norm;
use nn::{ParamId, Tape};
use rand::Rng;

use super::Agent;
use crate::metrics::Losses;
use crate::world_model::Batch;
use crate::AgentError;

impl Agent {
    /// One update of world model, actor and value on `batch`, each from its own loss with the
    /// pre-update weights (as DreamerV1), each clipped to `train.grad_clip` (the world model's to
    /// `train.model_grad_clip` where set). With
    /// `learn_behavior` false only the world model learns (no imagination is run): the
    /// `train.behavior_warmup` updates.
    ///
    /// # Errors
    /// [`AgentError::Diverged`], naming the module and the loss term, gradient or parameter:
    /// when a loss or a gradient norm is not finite (the weights are then left untouched), or
    /// when a parameter is not finite after the update.
    pub fn train_step(
        &mut self,
        batch: &Batch,
        learn_behavior: bool,
        rng: &mut impl Rng,
    ) -> Result<Losses, AgentError> {
        let clip = self.config.train.grad_clip;
        let model_clip = self.config.train.model_grad_clip.unwrap_or(clip);
        let mut losses = Losses::new();
        let [model_ids, actor_ids, value_ids] = &self.ids;
        let mut return_scale = None;
        let (mut g_model, mut g_behavior) = {
            let tape = Tape::new(&self.store);
            tape.set_profiling(self.profiling);
            let model = self.world_model.loss(&tape, batch, rng);
            let behavior = learn_behavior.then(|| {
                let start = model.observed.flatten();
                self.behavior
                    .loss(&self.world_model, &start, &batch.live_rows(), rng)
            });
            losses.insert("model".into(), model.loss.item());
            for (name, v) in &model.terms {
                losses.insert((*name).into(), v.item());
            }
            if let Some(b) = &behavior {
                losses.insert("actor".into(), b.actor.item());
                losses.insert("value".into(), b.value.item());
                losses.insert("return".into(), b.mean_return);
                losses.insert("actor_entropy".into(), b.entropy);
                if let Some(s) = b.return_scale {
                    losses.insert("return_scale".into(), s.scale);
                    return_scale = Some(s);
                }
            }
            // The most specific term: the total `model` only when no term of it is named.
            let bad = losses
                .iter()
                .filter(|(_, v)| !v.is_finite())
                .min_by_key(|(name, _)| name.as_str() == "model");
            if let Some((name, v)) = bad {
                return Err(AgentError::Diverged(format!(
                    "loss term `{name}` of the {} is {v}",
                    module_of_loss(name)
                )));
            }
            let scale = self.config.train.reward_scale;
            losses.extend(crate::diagnostics::diagnostics(
                batch,
                &model,
                behavior.as_ref(),
                scale,
            ));
            // Each loss only for its own parameters: the actor's gradient flows through the
            // dynamics and the heads without computing their weight gradients.
            let (g_model, g_behavior) = match &behavior {
                Some(b) => {
                    let g_model = tape.backward_retain_for(model.loss, model_ids)?;
                    let g_actor = tape.backward_retain_for(b.actor, actor_ids)?;
                    let g_value = tape.backward_for(b.value, value_ids)?;
                    (g_model, Some((g_actor, g_value)))
                }
                None => (tape.backward_for(model.loss, model_ids)?, None),
            };
            if self.profiling {
                for (op, t) in tape.profile() {
                    let e = self.profile.entry(op).or_default();
                    e.calls += t.calls;
                    e.forward_s += t.forward_s;
                    e.backward_s += t.backward_s;
                }
            }
            (g_model, g_behavior)
        };
        let mut norms = vec![(
            "model_grad_norm",
            "world model",
            clip_grad_norm(&mut g_model, model_ids, model_clip),
        )];
        if let Some((g_actor, g_value)) = &mut g_behavior {
            let actor = clip_grad_norm(g_actor, actor_ids, clip);
            let value = clip_grad_norm(g_value, value_ids, clip);
            norms.push(("actor_grad_norm", "actor", actor));
            norms.push(("value_grad_norm", "value", value));
        }
        for (name, module, n) in norms {
            if !n.is_finite() {
                return Err(AgentError::Diverged(format!(
                    "the gradient norm of the {module} ({name}) is {n}"
                )));
            }
            losses.insert(name.into(), n);
        }
        self.model_opt.step(&mut self.store, &g_model);
        self.check_finite(model_ids, "world model")?;
        if let Some((g_actor, g_value)) = &g_behavior {
            self.actor_opt.step(&mut self.store, g_actor);
            self.value_opt.step(&mut self.store, g_value);
            if let Some(slow) = &self.behavior.slow {
                let updates = self.value_opt.step_count(value_ids[0]);
                slow.after_update(updates, &mut self.store);
            }
            self.check_finite(actor_ids, "actor")?;
            self.check_finite(value_ids, "value")?;
        }
        if let (Some(norm), Some(step)) = (&self.behavior.return_norm, return_scale) {
            norm.commit(&mut self.store, step);
        }
        Ok(losses)
    }

    /// [`AgentError::Diverged`] naming the first parameter of `ids` that holds a non-finite
    /// value (an optimiser step can overflow even from finite gradients).
    fn check_finite(&self, ids: &[ParamId], module: &str) -> Result<(), AgentError> {
        for &id in ids {
            if let Some(v) = self.store.get(id).data().iter().find(|v| !v.is_finite()) {
                return Err(AgentError::Diverged(format!(
                    "parameter `{}` of the {module} is {v} after the update",
                    self.store.name(id)
                )));
            }
        }
        Ok(())
    }
}

/// The module a loss term of [`Agent::train_step`] trains, for divergence messages.
fn module_of_loss(term: &str) -> &'static str {
    match term {
        "actor" | "actor_entropy" | "return" | "return_scale" => "actor",
        "value" => "value",
        _ => "world model",
    }
}
