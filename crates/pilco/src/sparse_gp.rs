//! Sparse GP dynamics model with the FITC approximation (Snelson & Ghahramani 2006;
//! Quiñonero-Candela & Rasmussen 2005, §8), which PILCO's reference code switches to for large
//! data sets: M inducing inputs Z replace the N training inputs in every prediction, so moment
//! matching costs O(E² M² D) instead of O(E² N² D).
//!
//! Per output, with K_mm = k(Z, Z), K_mn = k(Z, X), Λ = diag(σ_f² − diag(K_nm K_mm⁻¹ K_mn)) + σ_ε² I
//! and Σ = (K_mm + K_mn Λ⁻¹ K_nm)⁻¹ (Q-C & R eq. 24 ff.):
//! μ(x) = k(x, Z) β with β = Σ K_mn Λ⁻¹ y, and σ²(x) = σ_f² − k(x, Z)(K_mm⁻¹ − Σ)k(Z, x).
//! That is exactly the exact GP's predictor form with Z as basis and K_mm⁻¹ − Σ in place of
//! K⁻¹, so the moment-matching formulas apply unchanged.
//!
//! Hyperparameters are not fitted to the FITC likelihood here: [`SparseGp::fit`] fits the exact
//! GP's marginal likelihood on a seeded random subset of the data and picks the inducing inputs
//! as another seeded random subset (inducing-input optimisation is not implemented).

use crate::error::{PilcoError, Result};
use crate::gp::{se_kernel_matrix, sq_dist, validate_data, Gp, GpFitConfig, GpHyperparameters};
use crate::linalg::{cholesky, cholesky_solve, lower_solve, lower_transpose_solve, Mat};
use crate::moment_matching::{moment_match_predictor, DynamicsModel, GaussianMap, MomentCache};
use crate::scalar::Scalar;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Jitter added to K_mm's diagonal, relative to σ_f², so nearby inducing inputs keep it
/// numerically positive definite.
pub const INDUCING_JITTER: f64 = 1e-8;

/// A FITC sparse multi-output GP (one set of hyperparameters per output, shared inducing inputs).
#[derive(Clone, Debug)]
pub struct SparseGp {
    inducing: Mat<f64>,
    hypers: Vec<GpHyperparameters>,
    /// β per output (E × M).
    beta: Mat<f64>,
    /// K_mm⁻¹ − Σ per output.
    variance_factor: Vec<Mat<f64>>,
}

/// Settings of [`SparseGp::fit`].
#[derive(Clone, Debug, PartialEq)]
pub struct SparseGpFitConfig {
    /// Number of inducing inputs M (capped at N).
    pub num_inducing: usize,
    /// Largest random subset the hyperparameters are fitted on (exact GP, O(n³) per evaluation).
    pub max_fit_points: usize,
    /// Settings of the exact-GP hyperparameter fit on that subset.
    pub gp: GpFitConfig,
}

impl Default for SparseGpFitConfig {
    fn default() -> Self {
        Self {
            num_inducing: 200,
            max_fit_points: 300,
            gp: GpFitConfig::default(),
        }
    }
}

impl SparseGp {
    /// The FITC predictor for training data (`inputs` N × D, `targets` N × E), inducing inputs
    /// (M × D) and hyperparameters (one set per output).
    pub fn new(
        inputs: &Mat<f64>,
        targets: &Mat<f64>,
        inducing: Mat<f64>,
        hypers: Vec<GpHyperparameters>,
    ) -> Result<Self> {
        validate_data(inputs, targets)?;
        let (n, d, e) = (inputs.rows(), inputs.cols(), targets.cols());
        let m = inducing.rows();
        if m == 0 {
            return Err(PilcoError::Empty {
                what: "inducing inputs".into(),
            });
        }
        inducing.check_shape("inducing inputs", m, d)?;
        if !inducing.is_finite() {
            return Err(PilcoError::invalid("inducing inputs", "not finite"));
        }
        if hypers.len() != e {
            return Err(PilcoError::dim(
                "GP hyperparameter sets (one per output)",
                e,
                hypers.len(),
            ));
        }
        let mut beta = Mat::zeros(e, m);
        let mut variance_factor = Vec::with_capacity(e);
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
            let sf2 = h.signal_variance();
            let mut kmm = se_kernel_matrix(&inducing, &inv_sq_ls, sf2);
            for i in 0..m {
                kmm[(i, i)] += INDUCING_JITTER * sf2;
            }
            let kmm_chol = cholesky(&kmm, "inducing covariance K_mm")?;
            let mut kmn = Mat::zeros(m, n);
            for i in 0..m {
                for j in 0..n {
                    kmn[(i, j)] =
                        sf2 * (-0.5 * sq_dist(inducing.row(i), inputs.row(j), &inv_sq_ls)).exp();
                }
            }
            // Everything below goes through V = L⁻¹ K_mn (K_mm = L Lᵀ) and
            // B = I + V Λ⁻¹ Vᵀ, so that K_mm + K_mn Λ⁻¹ K_nm = L B Lᵀ is never formed: with the
            // noise at PILCO's signal-to-noise bound (500) Λ⁻¹ reaches 2.5e5/σ_f², and that
            // matrix's condition number passes 1e16 for a few hundred transitions, where
            // Cholesky fails; B's eigenvalues are at least 1.
            let v = lower_solve(&kmm_chol, &kmn);
            // Λ_jj = σ_f² − k_jᵀ K_mm⁻¹ k_j + σ_ε² (= σ_f² − ‖v_j‖² + σ_ε²): the FITC correction
            // that keeps each training point's own prior variance exact.
            let lambda: Vec<f64> = (0..n)
                .map(|j| {
                    let q: f64 = (0..m).map(|i| v[(i, j)] * v[(i, j)]).sum();
                    (sf2 - q).max(0.0) + h.noise_variance()
                })
                .collect();
            let mut b_mat = Mat::identity(m);
            for p in 0..m {
                for q in 0..=p {
                    let s: f64 = (0..n).map(|j| v[(p, j)] * v[(q, j)] / lambda[j]).sum();
                    b_mat[(p, q)] += s;
                    if p != q {
                        b_mat[(q, p)] += s;
                    }
                }
            }
            let b_chol = cholesky(&b_mat, "FITC matrix I + V Λ⁻¹ Vᵀ")?;
            // β = (K_mm + K_mn Λ⁻¹ K_nm)⁻¹ K_mn Λ⁻¹ y = L⁻ᵀ B⁻¹ V Λ⁻¹ y.
            let rhs: Vec<f64> = (0..m)
                .map(|p| {
                    (0..n)
                        .map(|j| v[(p, j)] * targets[(j, a)] / lambda[j])
                        .sum()
                })
                .collect();
            let c = cholesky_solve(&b_chol, &Mat::from_row_major(m, 1, rhs)?);
            let b = lower_transpose_solve(&kmm_chol, &c);
            for p in 0..m {
                beta[(a, p)] = b[(p, 0)];
            }
            // K_mm⁻¹ − (K_mm + K_mn Λ⁻¹ K_nm)⁻¹ = L⁻ᵀ (I − B⁻¹) L⁻¹.
            let l_inv = lower_solve(&kmm_chol, &Mat::identity(m));
            let mut middle = cholesky_solve(&b_chol, &Mat::identity(m));
            for p in 0..m {
                for q in 0..m {
                    middle[(p, q)] = if p == q { 1.0 } else { 0.0 } - middle[(p, q)];
                }
            }
            let factor = l_inv.transpose().mul(&middle.mul(&l_inv));
            variance_factor.push(factor.symmetrized());
        }
        Ok(Self {
            inducing,
            hypers,
            beta,
            variance_factor,
        })
    }

    /// The FITC approximation of a fitted exact GP (its data and hyperparameters) with the given
    /// inducing inputs.
    pub fn from_gp(gp: &Gp, inducing: Mat<f64>) -> Result<Self> {
        Self::new(
            gp.inputs(),
            gp.targets(),
            inducing,
            gp.hyperparameters().to_vec(),
        )
    }

    /// Fits hyperparameters on a seeded random subset of at most `config.max_fit_points` rows and
    /// builds the FITC predictor on all rows with `config.num_inducing` seeded randomly chosen
    /// training inputs as inducing inputs.
    pub fn fit(
        inputs: &Mat<f64>,
        targets: &Mat<f64>,
        config: &SparseGpFitConfig,
        seed: u64,
    ) -> Result<Self> {
        validate_data(inputs, targets)?;
        if config.num_inducing == 0 || config.max_fit_points == 0 {
            return Err(PilcoError::invalid(
                "SparseGpFitConfig",
                "num_inducing and max_fit_points must be positive",
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let fit_rows = random_subset(inputs.rows(), config.max_fit_points, &mut rng);
        let exact = Gp::fit(
            select_rows(inputs, &fit_rows),
            select_rows(targets, &fit_rows),
            &config.gp,
            rng.random(),
        )?;
        let inducing_rows = random_subset(inputs.rows(), config.num_inducing, &mut rng);
        Self::new(
            inputs,
            targets,
            select_rows(inputs, &inducing_rows),
            exact.hyperparameters().to_vec(),
        )
    }

    /// The inducing inputs (M × D).
    pub fn inducing_inputs(&self) -> &Mat<f64> {
        &self.inducing
    }

    /// The hyperparameters, one set per output.
    pub fn hyperparameters(&self) -> &[GpHyperparameters] {
        &self.hypers
    }
}

impl DynamicsModel for SparseGp {
    fn input_dim(&self) -> usize {
        self.inducing.cols()
    }
    fn output_dim(&self) -> usize {
        self.hypers.len()
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let (m, d) = (self.inducing.rows(), self.inducing.cols());
        if x.len() != d {
            return Err(PilcoError::dim("sparse GP test input", d, x.len()));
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
            let k: Vec<f64> = (0..m)
                .map(|i| sf2 * (-0.5 * sq_dist(self.inducing.row(i), x, &inv_sq_ls)).exp())
                .collect();
            mean.push(k.iter().zip(self.beta.row(a)).map(|(k, b)| k * b).sum());
            let fk = self.variance_factor[a].mul_vec(&k);
            let explained: f64 = k.iter().zip(&fk).map(|(a, b)| a * b).sum();
            var.push((sf2 - explained).max(0.0));
        }
        Ok((mean, var))
    }
    fn moment_match_cached<T: Scalar>(
        &self,
        m: &[T],
        s: &Mat<T>,
        cache: &mut MomentCache,
    ) -> Result<GaussianMap<T>> {
        let factor = &self.variance_factor;
        moment_match_predictor(
            &self.inducing,
            &self.beta,
            factor,
            &self.hypers,
            m,
            s,
            Some(cache),
        )
    }
}

/// `k` distinct indices of `0..n` (all of them, in order, when k ≥ n), by a seeded partial
/// Fisher–Yates shuffle.
fn random_subset(n: usize, k: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..n).collect();
    if k >= n {
        return idx;
    }
    for i in 0..k {
        let j = rng.random_range(i..n);
        idx.swap(i, j);
    }
    idx.truncate(k);
    idx
}

/// The rows `rows` of `a`.
fn select_rows(a: &Mat<f64>, rows: &[usize]) -> Mat<f64> {
    let mut out = Mat::zeros(rows.len(), a.cols());
    for (r, &i) in rows.iter().enumerate() {
        for j in 0..a.cols() {
            out[(r, j)] = a[(i, j)];
        }
    }
    out
}

#[cfg(test)]
mod tests;
