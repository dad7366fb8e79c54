//! One training step: the world model, then the actor and the value in imagination, each with
//! its optimiser, and the named losses of the step.

use nn::optim::clip_grad_norm;
use nn::{ParamId, Tape};
use rand::Rng;

use super::Agent;
use crate::behavior::BehaviorLoss;
use crate::losses::Terms;
use crate::metrics::Losses;
use crate::world_model::{Batch, ModelLoss};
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
        let (mut g_model, mut g_behavior, return_scale) = {
            let tape = Tape::new(&self.store);
            tape.set_profiling(self.profiling);
            let model = self.world_model.loss(&tape, batch, rng)?;
            let behavior = learn_behavior
                .then(|| {
                    let start = model.observed.flatten();
                    self.behavior
                        .loss(&self.world_model, &start, &batch.live_rows(), rng)
                })
                .transpose()?;
            let named = named_losses(&model, behavior.as_ref());
            for l in &named {
                losses.insert(l.key.clone(), l.value);
            }
            // The most specific term: a total only when none of its terms is named.
            let bad = named
                .iter()
                .filter(|l| !l.value.is_finite())
                .min_by_key(|l| l.total);
            if let Some(l) = bad {
                return Err(AgentError::Diverged(format!(
                    "loss term `{}` of the {} is {}",
                    l.name, l.module, l.value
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
            (g_model, g_behavior, behavior.and_then(|b| b.return_scale))
        };
        let mut norms = vec![(
            "grad_norm/model",
            "world model",
            clip_grad_norm(&mut g_model, model_ids, model_clip),
        )];
        if let Some((g_actor, g_value)) = &mut g_behavior {
            let actor = clip_grad_norm(g_actor, actor_ids, clip);
            let value = clip_grad_norm(g_value, value_ids, clip);
            norms.push(("grad_norm/actor", "actor", actor));
            norms.push(("grad_norm/value", "value", value));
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

/// One scalar of a training step's losses.
struct Named {
    /// Its `metrics.jsonl` key.
    key: String,
    /// The term's name in its loss (divergence messages say it).
    name: &'static str,
    /// What the loss trains ([`Terms::module`]).
    module: &'static str,
    value: f32,
    /// Whether it is a loss's total (`loss/model`, `loss/actor`, `loss/value`).
    total: bool,
}

/// A step's losses as `metrics.jsonl` names them: `loss/<term>` for each named term of the
/// three losses and `loss/model`, `loss/actor`, `loss/value` for their totals; the balanced
/// divergence's own terms `loss/dyn`, `loss/rep`; and the values a divergence shows in that are
/// not losses: `diag/div` (the raw mean divergence), `diag/return` (the mean imagined λ-return),
/// `diag/actor_entropy` and `diag/return_scale`.
fn named_losses(model: &ModelLoss<'_>, behavior: Option<&BehaviorLoss<'_>>) -> Vec<Named> {
    let mut out = NamedLosses(Vec::new());
    out.loss(&model.terms, "model", model.loss.item());
    // Unbalanced, the divergence's one term is the world model's `div` itself (kept once).
    for (name, v) in &model.divergence.terms {
        out.add("loss", name, "world model", v.item(), false);
    }
    let div = model.divergence.value.item();
    out.add("diag", "div", "world model", div, false);
    if let Some(b) = behavior {
        out.loss(&b.actor_terms, "actor", b.actor.item());
        out.loss(&b.value_terms, "value", b.value.item());
        out.add("diag", "return", "actor", b.mean_return, false);
        out.add("diag", "actor_entropy", "actor", b.entropy, false);
        if let Some(s) = b.return_scale {
            out.add("diag", "return_scale", "actor", s.scale, false);
        }
    }
    out.0
}

struct NamedLosses(Vec<Named>);

impl NamedLosses {
    /// `prefix/name`, unless a scalar of that key is already there.
    fn add(
        &mut self,
        prefix: &str,
        name: &'static str,
        module: &'static str,
        value: f32,
        total: bool,
    ) {
        let key = format!("{prefix}/{name}");
        if !self.0.iter().any(|l| l.key == key) {
            self.0.push(Named {
                key,
                name,
                module,
                value,
                total,
            });
        }
    }

    /// Each term of a loss, then its total `loss/<total>`.
    fn loss(&mut self, terms: &Terms<'_>, total: &'static str, value: f32) {
        for (name, v) in terms.iter() {
            self.add("loss", name, terms.module, v.item(), false);
        }
        self.add("loss", total, terms.module, value, true);
    }
}
