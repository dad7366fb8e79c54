//! Policies π(x) and their moment matching for a Gaussian state x ~ N(m, S) (PILCO paper §2.2,
//! "Predictive distribution of the control"; thesis §3.5): the action mean, covariance and the
//! S⁻¹-premultiplied state–action covariance C (Cov[x, u] = S C), as a [`GaussianMap`].
//!
//! Both policies expose their parameters as one flat vector so the rollout can differentiate the
//! expected cost with respect to them and an optimiser can update them.

use crate::error::{PilcoError, Result};
use crate::linalg::{cholesky, cholesky_solve, Mat};
use crate::moment_matching::{check_gaussian, moment_match_se, GaussianMap, SeGpParts};
use crate::scalar::Scalar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A policy that can be moment matched for a Gaussian state with parameters of any [`Scalar`].
pub trait Controller {
    /// State dimension D.
    fn state_dim(&self) -> usize;
    /// Action dimension U (before saturation).
    fn action_dim(&self) -> usize;
    /// The current parameter vector.
    fn params(&self) -> Vec<f64>;
    /// Replaces the parameter vector; errors unless its length is `params().len()` and finite.
    fn set_params(&mut self, params: &[f64]) -> Result<()>;
    /// Moment matches x ~ N(m, S) through the policy with parameter vector `params` (used instead
    /// of the stored parameters, so the rollout can pass dual numbers).
    fn moment_match_with<T: Scalar>(
        &self,
        params: &[T],
        m: &[T],
        s: &Mat<T>,
    ) -> Result<GaussianMap<T>>;

    /// Number of parameters.
    fn num_params(&self) -> usize {
        self.params().len()
    }

    /// Moment matching with the stored parameters.
    fn moment_match<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<GaussianMap<T>> {
        let p: Vec<T> = self.params().into_iter().map(T::cst).collect();
        self.moment_match_with(&p, m, s)
    }

    /// The (unsaturated) action at a known state: the moment-matched mean for S = 0.
    fn act(&self, x: &[f64]) -> Result<Vec<f64>> {
        let s = Mat::zeros(x.len(), x.len());
        Ok(self.moment_match(x, &s)?.mean)
    }
}

/// Errors unless `params` has length `expected` and is finite.
fn check_params<T: Scalar>(params: &[T], expected: usize) -> Result<()> {
    if params.len() != expected {
        return Err(PilcoError::dim(
            "controller parameter vector",
            expected,
            params.len(),
        ));
    }
    if params.iter().any(|p| !p.re().is_finite()) {
        return Err(PilcoError::invalid("controller parameters", "not finite"));
    }
    Ok(())
}

/// The linear policy u = W x + b (thesis §3.5.1): E\[u\] = W m + b, Cov\[u\] = W S Wᵀ, C = Wᵀ.
/// Parameters: W row-major (U × D), then b (U).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearController {
    state_dim: usize,
    action_dim: usize,
    params: Vec<f64>,
}

impl LinearController {
    /// A linear policy from its gain `w` (U × D) and offset `b` (U).
    pub fn new(w: &Mat<f64>, b: &[f64]) -> Result<Self> {
        if b.len() != w.rows() {
            return Err(PilcoError::dim(
                "linear controller offset b (one per action)",
                w.rows(),
                b.len(),
            ));
        }
        let mut params = w.as_slice().to_vec();
        params.extend_from_slice(b);
        check_params(&params, params.len())?;
        Ok(Self {
            state_dim: w.cols(),
            action_dim: w.rows(),
            params,
        })
    }
}

impl Controller for LinearController {
    fn state_dim(&self) -> usize {
        self.state_dim
    }
    fn action_dim(&self) -> usize {
        self.action_dim
    }
    fn params(&self) -> Vec<f64> {
        self.params.clone()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        check_params(params, self.params.len())?;
        self.params = params.to_vec();
        Ok(())
    }
    fn moment_match_with<T: Scalar>(
        &self,
        params: &[T],
        m: &[T],
        s: &Mat<T>,
    ) -> Result<GaussianMap<T>> {
        let (d, u) = (self.state_dim, self.action_dim);
        check_params(params, d * u + u)?;
        check_gaussian("controller state", m, s, d)?;
        let w = Mat::from_row_major(u, d, params[..d * u].to_vec())?;
        let mut mean = w.mul_vec(m);
        for (mu, &b) in mean.iter_mut().zip(&params[d * u..]) {
            *mu += b;
        }
        let wt = w.transpose();
        let cov = w.mul(&s.mul(&wt)).symmetrized();
        Ok(GaussianMap { mean, cov, io: wt })
    }
}

/// The RBF policy (thesis §3.5.2): the mean of a GP with SE kernel, unit signal variance and a
/// fixed small noise, whose pseudo training inputs (the basis-function centres), pseudo targets
/// and length-scales are the policy parameters. It is a deterministic function of the state, so
/// its moment matching has no latent-variance term.
///
/// Parameters, flat: centres (n × D row-major), targets (n × U row-major), log length-scales
/// (U × D row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct RbfController {
    state_dim: usize,
    action_dim: usize,
    num_basis: usize,
    noise_variance: f64,
    params: Vec<f64>,
}

/// The pseudo-noise standard deviation of the RBF policy's GP, as in PILCO's reference code; it
/// regularises the pseudo-training kernel matrix.
pub const RBF_POLICY_NOISE_STD: f64 = 0.01;

impl RbfController {
    /// A policy from its centres (n × D), targets (n × U) and log length-scales (U × D).
    pub fn from_parts(
        centers: &Mat<f64>,
        targets: &Mat<f64>,
        log_lengthscales: &Mat<f64>,
    ) -> Result<Self> {
        let (n, d) = (centers.rows(), centers.cols());
        if n == 0 {
            return Err(PilcoError::Empty {
                what: "RBF controller centres".into(),
            });
        }
        let u = targets.cols();
        targets.check_shape("RBF controller targets", n, u)?;
        log_lengthscales.check_shape("RBF controller log length-scales", u, d)?;
        let mut params = centers.as_slice().to_vec();
        params.extend_from_slice(targets.as_slice());
        params.extend_from_slice(log_lengthscales.as_slice());
        check_params(&params, params.len())?;
        let noise_variance = RBF_POLICY_NOISE_STD * RBF_POLICY_NOISE_STD;
        Ok(Self {
            state_dim: d,
            action_dim: u,
            num_basis: n,
            noise_variance,
            params,
        })
    }

    /// A policy with `num_basis` centres drawn from N(center_mean, diag(center_std²)), targets
    /// from N(0, 0.1²) and unit length-scales (PILCO initialises centres from the initial-state
    /// distribution and targets near zero), deterministic given `seed`.
    pub fn random(
        action_dim: usize,
        num_basis: usize,
        center_mean: &[f64],
        center_std: &[f64],
        seed: u64,
    ) -> Result<Self> {
        let d = center_mean.len();
        if center_std.len() != d {
            return Err(PilcoError::dim(
                "RBF controller centre std (one per state)",
                d,
                center_std.len(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut normal = || crate::sampling::standard_normal(&mut rng);
        let mut centers = Vec::with_capacity(num_basis * d);
        for _ in 0..num_basis {
            for q in 0..d {
                centers.push(center_mean[q] + center_std[q] * normal());
            }
        }
        let targets: Vec<f64> = (0..num_basis * action_dim)
            .map(|_| 0.1 * normal())
            .collect();
        Self::from_parts(
            &Mat::from_row_major(num_basis, d, centers)?,
            &Mat::from_row_major(num_basis, action_dim, targets)?,
            &Mat::zeros(action_dim, d),
        )
    }

    /// Number of basis functions n.
    pub fn num_basis(&self) -> usize {
        self.num_basis
    }
}

impl Controller for RbfController {
    fn state_dim(&self) -> usize {
        self.state_dim
    }
    fn action_dim(&self) -> usize {
        self.action_dim
    }
    fn params(&self) -> Vec<f64> {
        self.params.clone()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        check_params(params, self.params.len())?;
        self.params = params.to_vec();
        Ok(())
    }
    fn moment_match_with<T: Scalar>(
        &self,
        params: &[T],
        m: &[T],
        s: &Mat<T>,
    ) -> Result<GaussianMap<T>> {
        let (n, d, u) = (self.num_basis, self.state_dim, self.action_dim);
        check_params(params, n * d + n * u + u * d)?;
        check_gaussian("controller state", m, s, d)?;
        let centers = Mat::from_row_major(n, d, params[..n * d].to_vec())?;
        let targets = Mat::from_row_major(n, u, params[n * d..n * d + n * u].to_vec())?;
        let log_ls = &params[n * d + n * u..];
        let mut inv_ls = Mat::zeros(u, d);
        for a in 0..u {
            for q in 0..d {
                inv_ls[(a, q)] = (-log_ls[a * d + q]).exp();
            }
        }
        // β_a = (K_a + σ²I)⁻¹ y_a over the pseudo training set, differentiable in the parameters.
        let mut beta = Mat::zeros(u, n);
        for a in 0..u {
            let mut k = Mat::zeros(n, n);
            for i in 0..n {
                for j in 0..=i {
                    let mut dist = T::zero();
                    for q in 0..d {
                        let diff = (centers[(i, q)] - centers[(j, q)]) * inv_ls[(a, q)];
                        dist += diff * diff;
                    }
                    let v = (dist * -0.5).exp();
                    k[(i, j)] = v;
                    k[(j, i)] = v;
                }
                k[(i, i)] += T::cst(self.noise_variance);
            }
            let l = cholesky(&k, "RBF controller pseudo-training covariance")?;
            let y = Mat::from_row_major(n, 1, (0..n).map(|i| targets[(i, a)]).collect())?;
            let b = cholesky_solve(&l, &y);
            for i in 0..n {
                beta[(a, i)] = b[(i, 0)];
            }
        }
        let signal = vec![T::one(); u];
        let parts = SeGpParts {
            inputs: &centers,
            beta: &beta,
            inv_lengthscales: &inv_ls,
            signal_variance: &signal,
            inv_k: None,
            constant_basis: false,
        };
        moment_match_se(&parts, m, s, None)
    }
}

#[cfg(test)]
mod tests;
