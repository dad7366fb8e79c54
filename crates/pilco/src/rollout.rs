//! PILCO's long-term prediction and policy evaluation (PILCO paper §2.2–2.3, thesis §3.3–3.6):
//! propagating the state Gaussian through policy, saturation and GP dynamics model for a horizon,
//! summing the expected saturating cost J(θ) = Σ_{t=1}^{H} E[c(x_t)], and its gradient dJ/dθ with
//! respect to the policy parameters θ.
//!
//! One step (paper eqs. 10–12; thesis §3.3): from x ~ N(m, S) the policy gives u's moments and
//! C_xu = S⁻¹Cov[x, u]; the saturation gives ũ's moments and C_uũ, so Cov[x, ũ] = S C_xu C_uũ;
//! the joint z = (x, ũ) is taken Gaussian, the GP moment match gives Δ's moments and
//! Cov[z, Δ] = Σ_z C_zΔ, and x' = x + Δ has
//! m' = m + E\[Δ\], S' = S + Cov\[Δ\] + Cov\[x, Δ\] + Cov\[x, Δ\]ᵀ.
//!
//! Gradient method: forward-mode automatic differentiation. Every formula on the path (policy,
//! saturation, GP moment matching, cost) is written once, generic over [`Scalar`], and evaluated
//! with [`Dual`] numbers carrying [`GRADIENT_LANES`] derivative lanes, so the gradient is exact to
//! rounding and cannot drift from the forward maths (the analytic chain rule of thesis App. E is
//! long and error-prone to transcribe; reverse mode would need a tape holding every one of the
//! O(H E² N²) kernel terms). Plain forward mode costs ⌈P / lanes⌉ rollouts for P policy
//! parameters; two things remove most of that: the dominant O(E² N²) covariance sum of the
//! dynamics GP is evaluated in `f64`, its derivative carried by D × D weighted moments
//! (`moment_matching::second_moment`), and those `f64` moments are computed once per step and
//! reused by every later pass through a [`MomentCache`] (all passes visit the same values).
//! Measured on the shared, heavily loaded 2-core development machine with D = 6, U = 2, an
//! N = 300 exact GP, H = 30 and a 30-centre RBF policy (P = 252): `f64` rollout 2.5–3.3 s,
//! gradient 7.3 s (34 s without the cache, 364 s with all-dual sums and 8 lanes). A FITC model
//! with M inducing inputs scales the N² part by (M / N)².

use crate::controller::Controller;
use crate::cost::SaturatingCost;
use crate::error::{PilcoError, Result};
use crate::gp::Gp;
use crate::linalg::Mat;
use crate::moment_matching::{check_gaussian, DynamicsModel, MomentCache};
use crate::optim::{minimize_lbfgs, LbfgsConfig, Minimum};
use crate::saturation::SineSaturation;
use crate::scalar::{Dual, Scalar};

/// Derivative lanes per forward-mode pass of [`PolicyObjective::total_cost_and_gradient`].
pub const GRADIENT_LANES: usize = 32;

/// A Gaussian belief over the state: mean and covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct StateBelief<T> {
    /// Mean (length D).
    pub mean: Vec<T>,
    /// Covariance (D × D).
    pub cov: Mat<T>,
}

/// Everything fixed while the policy is optimised: the learned dynamics, the optional action
/// saturation, the cost, the initial-state distribution and the horizon.
#[derive(Clone, Debug)]
pub struct PolicyObjective<'a, M: DynamicsModel = Gp> {
    /// GP model of Δx = x_{t+1} − x_t from inputs (x_t, ũ_t): D + U inputs, D outputs.
    pub dynamics: &'a M,
    /// Squashing of the policy output into the action bounds; `None` applies the raw output.
    pub saturation: Option<&'a SineSaturation>,
    /// The per-step cost.
    pub cost: &'a SaturatingCost,
    /// The initial-state distribution p(x₀).
    pub initial: StateBelief<f64>,
    /// Number of predicted steps H (cost summed over x₁ … x_H).
    pub horizon: usize,
}

impl<M: DynamicsModel> PolicyObjective<'_, M> {
    /// Errors unless the dynamics model, saturation, cost, initial belief and `controller` agree
    /// on the state and action dimensions.
    pub fn validate(&self, controller: &impl Controller) -> Result<()> {
        let (d, u) = (controller.state_dim(), controller.action_dim());
        if self.dynamics.input_dim() != d + u {
            return Err(PilcoError::dim(
                "dynamics GP inputs (state + action)",
                d + u,
                self.dynamics.input_dim(),
            ));
        }
        if self.dynamics.output_dim() != d {
            return Err(PilcoError::dim(
                "dynamics GP outputs (state)",
                d,
                self.dynamics.output_dim(),
            ));
        }
        if let Some(sat) = self.saturation {
            if sat.u_max().len() != u {
                return Err(PilcoError::dim(
                    "saturation bounds (one per action)",
                    u,
                    sat.u_max().len(),
                ));
            }
        }
        if self.cost.state_dim() != d {
            return Err(PilcoError::dim(
                "cost target (state)",
                d,
                self.cost.state_dim(),
            ));
        }
        check_gaussian("initial state", &self.initial.mean, &self.initial.cov, d)
    }

    /// One PILCO step from `belief` with policy parameters `params` (equations in the module doc).
    pub fn step<T: Scalar, C: Controller>(
        &self,
        controller: &C,
        params: &[T],
        belief: &StateBelief<T>,
    ) -> Result<StateBelief<T>> {
        self.step_cached(controller, params, belief, &mut MomentCache::default())
    }

    /// [`PolicyObjective::step`] with the dynamics model's `f64` work cached in `cache`.
    fn step_cached<T: Scalar, C: Controller>(
        &self,
        controller: &C,
        params: &[T],
        belief: &StateBelief<T>,
        cache: &mut MomentCache,
    ) -> Result<StateBelief<T>> {
        // Cheap next to the moment matching, and it turns a mismatched model into an error
        // rather than a silently truncated state.
        self.validate(controller)?;
        let (m, s) = (&belief.mean, &belief.cov);
        let d = m.len();
        let policy = controller.moment_match_with(params, m, s)?;
        let (action_mean, action_cov, io) = match self.saturation {
            Some(sat) => {
                let squashed = sat.moment_match(&policy.mean, &policy.cov)?;
                (squashed.mean, squashed.cov, policy.io.mul(&squashed.io))
            }
            None => (policy.mean, policy.cov, policy.io),
        };
        let u = action_mean.len();
        // Joint Gaussian of z = (x, ũ) with Cov[x, ũ] = S · C.
        let cov_xu = s.mul(&io);
        let mut zm = m.clone();
        zm.extend_from_slice(&action_mean);
        let mut zs = Mat::zeros(d + u, d + u);
        for i in 0..d {
            for j in 0..d {
                zs[(i, j)] = s[(i, j)];
            }
            for j in 0..u {
                zs[(i, d + j)] = cov_xu[(i, j)];
                zs[(d + j, i)] = cov_xu[(i, j)];
            }
        }
        for i in 0..u {
            for j in 0..u {
                zs[(d + i, d + j)] = action_cov[(i, j)];
            }
        }
        let delta = self.dynamics.moment_match_cached(&zm, &zs, cache)?;
        let cov_x_delta = zs.mul(&delta.io).block(0, d, 0, d);
        let mean = m.iter().zip(&delta.mean).map(|(&a, &b)| a + b).collect();
        let cov = s
            .add(&delta.cov)
            .add(&cov_x_delta)
            .add(&cov_x_delta.transpose())
            .symmetrized();
        Ok(StateBelief { mean, cov })
    }

    /// The predicted beliefs x₀ … x_H under the controller's current parameters.
    pub fn predict_trajectory(
        &self,
        controller: &impl Controller,
    ) -> Result<Vec<StateBelief<f64>>> {
        self.validate(controller)?;
        let params = controller.params();
        let mut beliefs = vec![self.initial.clone()];
        for _ in 0..self.horizon {
            let next = self.step(controller, &params, &beliefs[beliefs.len() - 1])?;
            beliefs.push(next);
        }
        Ok(beliefs)
    }

    /// J(θ) = Σ_{t=1}^{H} E[c(x_t)] for parameters `params` of any scalar type.
    pub fn total_cost_with<T: Scalar, C: Controller>(
        &self,
        controller: &C,
        params: &[T],
    ) -> Result<T> {
        let mut caches = vec![MomentCache::default(); self.horizon];
        self.total_cost_cached(controller, params, &mut caches)
    }

    /// J(θ) with one [`MomentCache`] per step, so passes over different derivative lanes share
    /// the dynamics model's `f64` work (their values, hence the cached points, are identical).
    fn total_cost_cached<T: Scalar, C: Controller>(
        &self,
        controller: &C,
        params: &[T],
        caches: &mut Vec<MomentCache>,
    ) -> Result<T> {
        self.validate(controller)?;
        caches.resize(self.horizon, MomentCache::default());
        let mut belief = StateBelief {
            mean: self.initial.mean.iter().map(|&v| T::cst(v)).collect(),
            cov: self.initial.cov.lift(),
        };
        let mut total = T::zero();
        for cache in caches.iter_mut() {
            belief = self.step_cached(controller, params, &belief, cache)?;
            total += self.cost.expected(&belief.mean, &belief.cov)?;
        }
        Ok(total)
    }

    /// J(θ) and dJ/dθ at `params`, by forward-mode differentiation in passes of
    /// [`GRADIENT_LANES`] parameters.
    pub fn total_cost_and_gradient(
        &self,
        controller: &impl Controller,
        params: &[f64],
    ) -> Result<(f64, Vec<f64>)> {
        if params.len() != controller.num_params() {
            return Err(PilcoError::dim(
                "controller parameter vector",
                controller.num_params(),
                params.len(),
            ));
        }
        let mut grad = vec![0.0; params.len()];
        let mut value = None;
        // At least one pass so a parameter-free controller still gets its value.
        let passes = params.len().div_ceil(GRADIENT_LANES).max(1);
        let mut caches = vec![MomentCache::default(); self.horizon];
        for pass in 0..passes {
            let first = pass * GRADIENT_LANES;
            let duals: Vec<Dual<GRADIENT_LANES>> = params
                .iter()
                .enumerate()
                .map(|(k, &p)| Dual::variable(p, k.wrapping_sub(first)))
                .collect();
            let total = self.total_cost_cached(controller, &duals, &mut caches)?;
            for (lane, g) in grad.iter_mut().skip(first).take(GRADIENT_LANES).enumerate() {
                *g = total.eps[lane];
            }
            value = Some(total.re);
        }
        Ok((value.unwrap_or(f64::NAN), grad))
    }

    /// Minimises J(θ) over the controller's parameters with L-BFGS from its current parameters,
    /// leaving the best parameters found in `controller`.
    pub fn optimize_controller<C: Controller>(
        &self,
        controller: &mut C,
        config: &LbfgsConfig,
    ) -> Result<Minimum> {
        self.validate(controller)?;
        let x0 = controller.params();
        let min = {
            let c: &C = controller;
            minimize_lbfgs(|p| self.total_cost_and_gradient(c, p), &x0, config)?
        };
        controller.set_params(&min.x)?;
        Ok(min)
    }
}

#[cfg(test)]
mod tests;
