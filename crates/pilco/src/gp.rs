//! Gaussian-process regression with the squared-exponential ARD kernel, one independent GP per
//! output dimension sharing the training inputs: PILCO's dynamics model (x, u) ↦ Δx
//! (PILCO paper §2.1, thesis §2.1–2.2 and §3.2).
//!
//! Kernel (thesis eq. 2.3): k(x, x') = σ_f² exp(−½ (x − x')ᵀ Λ⁻¹ (x − x')), Λ = diag(ℓ₁², …, ℓ_D²),
//! plus noise σ_ε² on the diagonal of the training covariance. Hyperparameters are optimised on
//! their logarithms by maximising the log marginal likelihood (Rasmussen & Williams, GPML eq. 5.8,
//! gradient eq. 5.9), with restarts from seeded initial points.
//!
//! Inputs and targets are used as given: callers should scale them to comparable, unit-order
//! ranges, as PILCO implementations do.

use crate::error::{PilcoError, Result};
use crate::linalg::{cholesky, cholesky_logdet, cholesky_solve, Mat};
use crate::optim::{minimize_lbfgs, LbfgsConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The hyperparameters of one output's GP, stored as logarithms so optimisation is unconstrained.
#[derive(Clone, Debug, PartialEq)]
pub struct GpHyperparameters {
    /// log ℓ_d for each input dimension d (length-scales, in input units).
    pub log_lengthscales: Vec<f64>,
    /// log σ_f (signal standard deviation, in target units).
    pub log_signal_std: f64,
    /// log σ_ε (observation-noise standard deviation, in target units).
    pub log_noise_std: f64,
}

impl GpHyperparameters {
    /// The length-scales ℓ_d.
    pub fn lengthscales(&self) -> Vec<f64> {
        self.log_lengthscales.iter().map(|v| v.exp()).collect()
    }

    /// σ_f².
    pub fn signal_variance(&self) -> f64 {
        (2.0 * self.log_signal_std).exp()
    }

    /// σ_ε².
    pub fn noise_variance(&self) -> f64 {
        (2.0 * self.log_noise_std).exp()
    }

    /// The flat log-parameter vector [log ℓ₁ … log ℓ_D, log σ_f, log σ_ε].
    pub fn to_vec(&self) -> Vec<f64> {
        let mut v = self.log_lengthscales.clone();
        v.push(self.log_signal_std);
        v.push(self.log_noise_std);
        v
    }

    /// The inverse of [`GpHyperparameters::to_vec`]; errors unless `v.len() == input_dim + 2`.
    pub fn from_vec(v: &[f64], input_dim: usize) -> Result<Self> {
        if v.len() != input_dim + 2 {
            return Err(PilcoError::dim(
                "GP log-parameter vector",
                input_dim + 2,
                v.len(),
            ));
        }
        Ok(Self {
            log_lengthscales: v[..input_dim].to_vec(),
            log_signal_std: v[input_dim],
            log_noise_std: v[input_dim + 1],
        })
    }
}

/// Settings of [`Gp::fit`].
#[derive(Clone, Debug, PartialEq)]
pub struct GpFitConfig {
    /// Optimisations from different initial points per output (≥ 1); the lowest NLML wins. The
    /// first starts from data-derived defaults, the rest from seeded perturbations of them.
    pub restarts: usize,
    /// Spread (in log units) of the uniform perturbation of the restarts' initial points.
    pub restart_spread: f64,
    /// Optimiser settings for each restart.
    pub lbfgs: LbfgsConfig,
    /// Soft bounds on the hyperparameters; `None` fits the plain marginal likelihood.
    pub curb: Option<HyperparameterCurb>,
}

/// PILCO's soft hyperparameter bounds (the `hypCurb` penalty of the PILCO reference code): a
/// steep penalty Σ_d ((log ℓ_d − log std(x_d)) / log r_ℓ)^p + ((log σ_f − log σ_ε) / log r_snr)^p
/// added to the NLML. It keeps length-scales within a factor r_ℓ of the input spread and the
/// signal-to-noise ratio below r_snr, which bounds the condition number of K + σ_ε²I: without it
/// near-linear data drive ℓ → ∞ and σ_f/σ_ε → ∞, and moment matching's σ_f² − tr(K⁻¹Q) loses
/// every significant digit to cancellation.
#[derive(Clone, Debug, PartialEq)]
pub struct HyperparameterCurb {
    /// Largest ratio r_ℓ between a length-scale and its input's standard deviation (either way).
    pub max_lengthscale_ratio: f64,
    /// Largest signal-to-noise ratio r_snr = σ_f / σ_ε.
    pub max_signal_to_noise: f64,
    /// Penalty power p (even; large makes the bound a steep wall).
    pub power: i32,
}

impl Default for HyperparameterCurb {
    fn default() -> Self {
        Self {
            max_lengthscale_ratio: 100.0,
            max_signal_to_noise: 500.0,
            power: 30,
        }
    }
}

impl HyperparameterCurb {
    /// The penalty and its gradient in the log-parameters, given the inputs' standard deviations.
    fn penalty(&self, theta: &[f64], input_std: &[f64]) -> (f64, Vec<f64>) {
        let d = input_std.len();
        let p = self.power;
        let mut grad = vec![0.0; theta.len()];
        let mut value = 0.0;
        let mut wall = |r: f64, scale: f64| -> f64 {
            value += r.powi(p);
            f64::from(p) * r.powi(p - 1) / scale
        };
        let ls_scale = self.max_lengthscale_ratio.ln();
        for q in 0..d {
            grad[q] = wall((theta[q] - input_std[q].ln()) / ls_scale, ls_scale);
        }
        let snr_scale = self.max_signal_to_noise.ln();
        let g = wall((theta[d] - theta[d + 1]) / snr_scale, snr_scale);
        grad[d] = g;
        grad[d + 1] = -g;
        (value, grad)
    }
}

impl Default for GpFitConfig {
    fn default() -> Self {
        Self {
            restarts: 3,
            restart_spread: 1.0,
            lbfgs: LbfgsConfig {
                max_iters: 200,
                ..LbfgsConfig::default()
            },
            curb: Some(HyperparameterCurb::default()),
        }
    }
}

/// Negative log marginal likelihood of one output's GP and its gradient with respect to the
/// log-parameter vector of [`GpHyperparameters::to_vec`] (GPML eqs. 5.8–5.9):
/// NLML = ½ yᵀK⁻¹y + ½ log|K| + (N/2) log 2π, ∂NLML/∂θ = ½ tr((K⁻¹ − ααᵀ) ∂K/∂θ), α = K⁻¹y.
pub fn negative_log_marginal_likelihood(
    inputs: &Mat<f64>,
    targets: &[f64],
    hyp: &GpHyperparameters,
) -> Result<(f64, Vec<f64>)> {
    let (n, d) = (inputs.rows(), inputs.cols());
    if targets.len() != n {
        return Err(PilcoError::dim(
            "GP targets (one per input row)",
            n,
            targets.len(),
        ));
    }
    if hyp.log_lengthscales.len() != d {
        return Err(PilcoError::dim(
            "GP log length-scales",
            d,
            hyp.log_lengthscales.len(),
        ));
    }
    let inv_sq_ls: Vec<f64> = hyp
        .log_lengthscales
        .iter()
        .map(|l| (-2.0 * l).exp())
        .collect();
    let kf = se_kernel_matrix(inputs, &inv_sq_ls, hyp.signal_variance());
    let mut k = kf.clone();
    let noise = hyp.noise_variance();
    for i in 0..n {
        k[(i, i)] += noise;
    }
    let l = cholesky(&k, "GP training covariance K + σ²I")?;
    let y = Mat::from_row_major(n, 1, targets.to_vec())?;
    let alpha = cholesky_solve(&l, &y);
    let data_fit: f64 = (0..n).map(|i| targets[i] * alpha[(i, 0)]).sum();
    let nlml = 0.5 * data_fit
        + 0.5 * cholesky_logdet(&l)
        + 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    // W = K⁻¹ − ααᵀ; every gradient is ½ Σᵢⱼ Wᵢⱼ ∂Kᵢⱼ/∂θ.
    let mut w = cholesky_solve(&l, &Mat::identity(n));
    for i in 0..n {
        for j in 0..n {
            w[(i, j)] -= alpha[(i, 0)] * alpha[(j, 0)];
        }
    }
    let mut grad = vec![0.0; d + 2];
    for i in 0..n {
        for j in 0..n {
            let wk = w[(i, j)] * kf[(i, j)];
            // ∂K/∂log ℓ_q = K_f ⊙ (x_q − x'_q)²/ℓ_q².
            for q in 0..d {
                let diff = inputs[(i, q)] - inputs[(j, q)];
                grad[q] += 0.5 * wk * diff * diff * inv_sq_ls[q];
            }
            // ∂K/∂log σ_f = 2 K_f.
            grad[d] += wk;
        }
        // ∂K/∂log σ_ε = 2σ_ε² I.
        grad[d + 1] += w[(i, i)] * noise;
    }
    Ok((nlml, grad))
}

/// K_f with entries σ_f² exp(−½ Σ_q (x_iq − x_jq)² / ℓ_q²) (no noise).
pub(crate) fn se_kernel_matrix(inputs: &Mat<f64>, inv_sq_ls: &[f64], signal_var: f64) -> Mat<f64> {
    let n = inputs.rows();
    let mut k = Mat::zeros(n, n);
    for i in 0..n {
        for j in 0..=i {
            let v = signal_var * (-0.5 * sq_dist(inputs.row(i), inputs.row(j), inv_sq_ls)).exp();
            k[(i, j)] = v;
            k[(j, i)] = v;
        }
    }
    k
}

/// Σ_q (a_q − b_q)² w_q.
pub(crate) fn sq_dist(a: &[f64], b: &[f64], w: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(w)
        .map(|((x, y), w)| (x - y) * (x - y) * w)
        .sum()
}

/// A trained multi-output GP: E independent SE-ARD GPs over the same N × D training inputs, with
/// the factorisations moment matching needs (β = K⁻¹y and K⁻¹ per output) cached.
#[derive(Clone, Debug)]
pub struct Gp {
    inputs: Mat<f64>,
    targets: Mat<f64>,
    hypers: Vec<GpHyperparameters>,
    /// β_a = (K_a + σ_ε,a² I)⁻¹ y_a, one row per output (E × N).
    pub(crate) beta: Mat<f64>,
    /// (K_a + σ_ε,a² I)⁻¹ per output.
    pub(crate) inv_k: Vec<Mat<f64>>,
    chol: Vec<Mat<f64>>,
}

impl Gp {
    /// A GP with given hyperparameters (one set per target column); computes the factorisations.
    pub fn new(
        inputs: Mat<f64>,
        targets: Mat<f64>,
        hypers: Vec<GpHyperparameters>,
    ) -> Result<Self> {
        validate_data(&inputs, &targets)?;
        let (n, d, e) = (inputs.rows(), inputs.cols(), targets.cols());
        if hypers.len() != e {
            return Err(PilcoError::dim(
                "GP hyperparameter sets (one per output)",
                e,
                hypers.len(),
            ));
        }
        let mut beta = Mat::zeros(e, n);
        let mut inv_k = Vec::with_capacity(e);
        let mut chol = Vec::with_capacity(e);
        for (a, h) in hypers.iter().enumerate() {
            if h.log_lengthscales.len() != d {
                return Err(PilcoError::dim(
                    "GP log length-scales",
                    d,
                    h.log_lengthscales.len(),
                ));
            }
            if !h.to_vec().iter().all(|v| v.is_finite()) {
                return Err(PilcoError::invalid("GP hyperparameters", "not finite"));
            }
            let inv_sq_ls: Vec<f64> = h
                .log_lengthscales
                .iter()
                .map(|l| (-2.0 * l).exp())
                .collect();
            let mut k = se_kernel_matrix(&inputs, &inv_sq_ls, h.signal_variance());
            for i in 0..n {
                k[(i, i)] += h.noise_variance();
            }
            let l = cholesky(&k, "GP training covariance K + σ²I")?;
            let y = Mat::from_row_major(n, 1, (0..n).map(|i| targets[(i, a)]).collect())?;
            let b = cholesky_solve(&l, &y);
            for i in 0..n {
                beta[(a, i)] = b[(i, 0)];
            }
            inv_k.push(cholesky_solve(&l, &Mat::identity(n)));
            chol.push(l);
        }
        Ok(Self {
            inputs,
            targets,
            hypers,
            beta,
            inv_k,
            chol,
        })
    }

    /// Fits the hyperparameters of every output by minimising its NLML (plus the curb penalty,
    /// when configured) with L-BFGS from
    /// `config.restarts` initial points (seeded by `seed`), keeping the best of each.
    pub fn fit(
        inputs: Mat<f64>,
        targets: Mat<f64>,
        config: &GpFitConfig,
        seed: u64,
    ) -> Result<Self> {
        validate_data(&inputs, &targets)?;
        if config.restarts == 0 {
            return Err(PilcoError::invalid(
                "GpFitConfig::restarts",
                "must be at least 1",
            ));
        }
        let (n, d) = (inputs.rows(), inputs.cols());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let input_std: Vec<f64> = (0..d)
            .map(|q| column_std(&mut (0..n).map(|i| inputs[(i, q)])))
            .collect();
        let mut hypers = Vec::with_capacity(targets.cols());
        for a in 0..targets.cols() {
            let y: Vec<f64> = (0..n).map(|i| targets[(i, a)]).collect();
            let default = default_hyperparameters(&inputs, &y);
            let mut best: Option<(f64, Vec<f64>)> = None;
            for restart in 0..config.restarts {
                let mut x0 = default.to_vec();
                if restart > 0 {
                    for v in &mut x0 {
                        *v += config.restart_spread * (2.0 * rng.random::<f64>() - 1.0);
                    }
                }
                let objective = |v: &[f64]| {
                    let hyp = GpHyperparameters::from_vec(v, d)?;
                    let (mut f, mut g) = negative_log_marginal_likelihood(&inputs, &y, &hyp)?;
                    if let Some(curb) = &config.curb {
                        let (pf, pg) = curb.penalty(v, &input_std);
                        f += pf;
                        g.iter_mut().zip(pg).for_each(|(a, b)| *a += b);
                    }
                    Ok((f, g))
                };
                // A restart whose initial point is numerically infeasible is skipped, not fatal.
                let Ok(min) = minimize_lbfgs(objective, &x0, &config.lbfgs) else {
                    continue;
                };
                if best.as_ref().is_none_or(|(f, _)| min.value < *f) {
                    best = Some((min.value, min.x));
                }
            }
            let Some((_, x)) = best else {
                return Err(PilcoError::invalid(
                    "GP fit",
                    "every restart failed at its initial point",
                ));
            };
            hypers.push(GpHyperparameters::from_vec(&x, d)?);
        }
        Self::new(inputs, targets, hypers)
    }

    /// Input dimension D.
    pub fn input_dim(&self) -> usize {
        self.inputs.cols()
    }

    /// Output dimension E.
    pub fn output_dim(&self) -> usize {
        self.targets.cols()
    }

    /// The training inputs (N × D).
    pub fn inputs(&self) -> &Mat<f64> {
        &self.inputs
    }

    /// The training targets (N × E).
    pub fn targets(&self) -> &Mat<f64> {
        &self.targets
    }

    /// The hyperparameters, one set per output.
    pub fn hyperparameters(&self) -> &[GpHyperparameters] {
        &self.hypers
    }

    /// The latent predictive mean and variance of every output at a deterministic input `x`
    /// (GPML eqs. 2.25–2.26): μ = k*ᵀβ, σ² = σ_f² − k*ᵀ(K + σ_ε²I)⁻¹k*. Add
    /// [`GpHyperparameters::noise_variance`] for the distribution of a noisy observation.
    pub fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let (n, d) = (self.inputs.rows(), self.inputs.cols());
        if x.len() != d {
            return Err(PilcoError::dim("GP test input", d, x.len()));
        }
        let mut mean = Vec::with_capacity(self.hypers.len());
        let mut var = Vec::with_capacity(self.hypers.len());
        for (a, h) in self.hypers.iter().enumerate() {
            let inv_sq_ls: Vec<f64> = h
                .log_lengthscales
                .iter()
                .map(|l| (-2.0 * l).exp())
                .collect();
            let sf2 = h.signal_variance();
            let ks: Vec<f64> = (0..n)
                .map(|i| sf2 * (-0.5 * sq_dist(self.inputs.row(i), x, &inv_sq_ls)).exp())
                .collect();
            mean.push(ks.iter().zip(self.beta.row(a)).map(|(k, b)| k * b).sum());
            // σ² = σ_f² − ‖L⁻¹k*‖² (forward substitution only).
            let l = &self.chol[a];
            let mut v = ks;
            for i in 0..n {
                let mut s = v[i];
                for k in 0..i {
                    s -= l[(i, k)] * v[k];
                }
                v[i] = s / l[(i, i)];
            }
            let explained: f64 = v.iter().map(|t| t * t).sum();
            var.push((sf2 - explained).max(0.0));
        }
        Ok((mean, var))
    }
}

/// Errors unless inputs and targets are non-empty, finite and have the same number of rows.
pub(crate) fn validate_data(inputs: &Mat<f64>, targets: &Mat<f64>) -> Result<()> {
    if inputs.rows() == 0 {
        return Err(PilcoError::Empty {
            what: "GP training inputs".into(),
        });
    }
    if targets.rows() != inputs.rows() {
        return Err(PilcoError::dim(
            "GP target rows (one per input row)",
            inputs.rows(),
            targets.rows(),
        ));
    }
    if inputs.cols() == 0 || targets.cols() == 0 {
        return Err(PilcoError::Empty {
            what: "GP input or target columns".into(),
        });
    }
    if !inputs.is_finite() || !targets.is_finite() {
        return Err(PilcoError::invalid(
            "GP training data",
            "contains NaN or infinity",
        ));
    }
    Ok(())
}

/// Population standard deviation, floored so a constant column still gives a usable scale.
fn column_std(values: &mut dyn Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.collect();
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
    var.sqrt().max(1e-3)
}

/// Data-derived initial point: ℓ_d = input std, σ_f = target std, σ_ε = σ_f / 10.
fn default_hyperparameters(inputs: &Mat<f64>, y: &[f64]) -> GpHyperparameters {
    let log_lengthscales = (0..inputs.cols())
        .map(|q| column_std(&mut (0..inputs.rows()).map(|i| inputs[(i, q)])).ln())
        .collect();
    let sf = column_std(&mut y.iter().copied());
    GpHyperparameters {
        log_lengthscales,
        log_signal_std: sf.ln(),
        log_noise_std: (0.1 * sf).ln(),
    }
}

#[cfg(test)]
mod tests;
