//! The PILCO loop (PILCO paper Alg. 1; thesis Alg. 2): record transitions, learn the GP dynamics
//! model, optimise the policy on the model's predicted expected cost, act with the policy, repeat.
//! [`Pilco`] owns the data, the model and the policy; the task (environment, episodes, state
//! scaling) stays with the caller.

use crate::controller::Controller;
use crate::cost::SaturatingCost;
use crate::error::{PilcoError, Result};
use crate::gp::{Gp, GpFitConfig};
use crate::linalg::Mat;
use crate::moment_matching::{DynamicsModel, GaussianMap, MomentCache};
use crate::optim::{LbfgsConfig, Minimum};
use crate::rollout::{PolicyObjective, StateBelief};
use crate::saturation::SineSaturation;
use crate::scalar::Scalar;
use crate::sparse_gp::{SparseGp, SparseGpFitConfig};

/// Settings of [`Pilco`].
#[derive(Clone, Debug, PartialEq)]
pub struct PilcoParams {
    /// Prediction horizon H in time steps (the policy is optimised for Σ_{t=1}^{H} E[c(x_t)]).
    pub horizon: usize,
    /// Exact-GP hyperparameter fitting.
    pub gp_fit: GpFitConfig,
    /// Number of recorded transitions above which the FITC sparse model replaces the exact GP
    /// (the exact GP costs O(N³) to fit and O(N²) per moment match).
    pub sparse_above: usize,
    /// The sparse model's settings, used above `sparse_above` transitions.
    pub sparse_fit: SparseGpFitConfig,
    /// Policy optimisation per learning iteration.
    pub policy_optimiser: LbfgsConfig,
    /// Seed of every random choice (GP restarts, inducing inputs); iteration k uses seed + k.
    pub seed: u64,
}

impl Default for PilcoParams {
    fn default() -> Self {
        Self {
            horizon: 30,
            gp_fit: GpFitConfig::default(),
            sparse_above: 400,
            sparse_fit: SparseGpFitConfig::default(),
            policy_optimiser: LbfgsConfig {
                max_iters: 50,
                ..LbfgsConfig::default()
            },
            seed: 0,
        }
    }
}

/// The dynamics model [`Pilco`] learned: exact below [`PilcoParams::sparse_above`] transitions,
/// FITC above.
#[derive(Clone, Debug)]
pub enum LearnedDynamics {
    /// Exact GP.
    Exact(Gp),
    /// FITC sparse GP.
    Sparse(SparseGp),
}

impl DynamicsModel for LearnedDynamics {
    fn input_dim(&self) -> usize {
        match self {
            Self::Exact(gp) => DynamicsModel::input_dim(gp),
            Self::Sparse(gp) => gp.input_dim(),
        }
    }
    fn output_dim(&self) -> usize {
        match self {
            Self::Exact(gp) => DynamicsModel::output_dim(gp),
            Self::Sparse(gp) => gp.output_dim(),
        }
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        match self {
            Self::Exact(gp) => DynamicsModel::predict(gp, x),
            Self::Sparse(gp) => gp.predict(x),
        }
    }
    fn moment_match_cached<T: Scalar>(
        &self,
        m: &[T],
        s: &Mat<T>,
        cache: &mut MomentCache,
    ) -> Result<GaussianMap<T>> {
        match self {
            Self::Exact(gp) => gp.moment_match_cached(m, s, cache),
            Self::Sparse(gp) => gp.moment_match_cached(m, s, cache),
        }
    }
}

/// A PILCO learner: data set of transitions, learned dynamics and the policy being improved.
#[derive(Clone, Debug)]
pub struct Pilco<C: Controller> {
    params: PilcoParams,
    controller: C,
    saturation: Option<SineSaturation>,
    cost: SaturatingCost,
    initial: StateBelief<f64>,
    /// Rows (x_t, ũ_t), flattened.
    inputs: Vec<f64>,
    /// Rows x_{t+1} − x_t, flattened.
    targets: Vec<f64>,
    model: Option<LearnedDynamics>,
    iteration: u64,
}

impl<C: Controller> Pilco<C> {
    /// A learner for `controller`, optionally squashed by `saturation`, minimising `cost` from the
    /// initial-state distribution `initial`; errors when their dimensions disagree.
    pub fn new(
        controller: C,
        saturation: Option<SineSaturation>,
        cost: SaturatingCost,
        initial: StateBelief<f64>,
        params: PilcoParams,
    ) -> Result<Self> {
        let (d, u) = (controller.state_dim(), controller.action_dim());
        if let Some(sat) = &saturation {
            if sat.u_max().len() != u {
                return Err(PilcoError::dim(
                    "saturation bounds (one per action)",
                    u,
                    sat.u_max().len(),
                ));
            }
        }
        if cost.state_dim() != d {
            return Err(PilcoError::dim("cost target (state)", d, cost.state_dim()));
        }
        crate::moment_matching::check_gaussian("initial state", &initial.mean, &initial.cov, d)?;
        if params.horizon == 0 {
            return Err(PilcoError::invalid(
                "PilcoParams::horizon",
                "must be at least 1",
            ));
        }
        Ok(Self {
            params,
            controller,
            saturation,
            cost,
            initial,
            inputs: Vec::new(),
            targets: Vec::new(),
            model: None,
            iteration: 0,
        })
    }

    /// Records one transition: state `x`, applied (saturated) action `u`, next state `x_next`.
    pub fn add_transition(&mut self, x: &[f64], u: &[f64], x_next: &[f64]) -> Result<()> {
        let (d, na) = (self.controller.state_dim(), self.controller.action_dim());
        if x.len() != d || x_next.len() != d {
            let found = if x.len() != d { x.len() } else { x_next.len() };
            return Err(PilcoError::dim("transition state", d, found));
        }
        if u.len() != na {
            return Err(PilcoError::dim("transition action", na, u.len()));
        }
        if x.iter().chain(u).chain(x_next).any(|v| !v.is_finite()) {
            return Err(PilcoError::invalid("transition", "not finite"));
        }
        self.inputs.extend_from_slice(x);
        self.inputs.extend_from_slice(u);
        self.targets
            .extend(x_next.iter().zip(x).map(|(a, b)| a - b));
        Ok(())
    }

    /// Number of recorded transitions N.
    pub fn num_transitions(&self) -> usize {
        self.targets.len() / self.controller.state_dim().max(1)
    }

    /// Fits the dynamics model to all recorded transitions (exact or FITC by
    /// [`PilcoParams::sparse_above`]).
    pub fn fit_dynamics(&mut self) -> Result<&LearnedDynamics> {
        let (d, u) = (self.controller.state_dim(), self.controller.action_dim());
        let n = self.num_transitions();
        if n == 0 {
            return Err(PilcoError::Empty {
                what: "PILCO transition data".into(),
            });
        }
        let inputs = Mat::from_row_major(n, d + u, self.inputs.clone())?;
        let targets = Mat::from_row_major(n, d, self.targets.clone())?;
        let seed = self.params.seed.wrapping_add(self.iteration);
        let model = if n > self.params.sparse_above {
            LearnedDynamics::Sparse(SparseGp::fit(
                &inputs,
                &targets,
                &self.params.sparse_fit,
                seed,
            )?)
        } else {
            LearnedDynamics::Exact(Gp::fit(inputs, targets, &self.params.gp_fit, seed)?)
        };
        Ok(self.model.insert(model))
    }

    /// Optimises the policy on the current model's predicted expected cost.
    pub fn optimize_policy(&mut self) -> Result<Minimum> {
        let model = self.model.as_ref().ok_or_else(|| PilcoError::Empty {
            what: "learned dynamics (call fit_dynamics first)".into(),
        })?;
        let objective = PolicyObjective {
            dynamics: model,
            saturation: self.saturation.as_ref(),
            cost: &self.cost,
            initial: self.initial.clone(),
            horizon: self.params.horizon,
        };
        objective.optimize_controller(&mut self.controller, &self.params.policy_optimiser)
    }

    /// One PILCO learning iteration: fit the model, then optimise the policy on it.
    pub fn learn(&mut self) -> Result<Minimum> {
        self.fit_dynamics()?;
        let min = self.optimize_policy()?;
        self.iteration += 1;
        Ok(min)
    }

    /// The action to apply at state `x`: the policy output, saturated when configured.
    pub fn act(&self, x: &[f64]) -> Result<Vec<f64>> {
        let u = self.controller.act(x)?;
        match &self.saturation {
            Some(sat) => sat.apply(&u),
            None => Ok(u),
        }
    }

    /// The model's predicted state beliefs x₀ … x_H under the current policy.
    pub fn predicted_trajectory(&self) -> Result<Vec<StateBelief<f64>>> {
        let model = self.model.as_ref().ok_or_else(|| PilcoError::Empty {
            what: "learned dynamics (call fit_dynamics first)".into(),
        })?;
        let objective = PolicyObjective {
            dynamics: model,
            saturation: self.saturation.as_ref(),
            cost: &self.cost,
            initial: self.initial.clone(),
            horizon: self.params.horizon,
        };
        objective.predict_trajectory(&self.controller)
    }

    /// The policy.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The learned dynamics model, once fitted.
    pub fn model(&self) -> Option<&LearnedDynamics> {
        self.model.as_ref()
    }

    /// The settings.
    pub fn params(&self) -> &PilcoParams {
        &self.params
    }
}

#[cfg(test)]
mod tests;
