//! Exact moment matching of a Gaussian input through squared-exponential GPs (PILCO paper §2.2,
//! eqs. 10–23; thesis §2.3.2–2.3.3): for x ~ N(m, S) and independent outputs f_a, the exact mean,
//! covariance and input–output covariance of f(x), where f is either a GP's full predictive
//! distribution (dynamics model, latent variance included) or only its mean function (the RBF
//! policy, thesis §3.5.2).
//!
//! Notation as in the thesis: νᵢ = xᵢ − m, Λ_a = diag(ℓ_a²), β_a = (K_a + σ_ε,a² I)⁻¹ y_a.
//! * mean (eq. 2.43–2.45): μ_a = β_aᵀ q_a, q_ai = σ_a² |SΛ_a⁻¹ + I|^{-½} exp(−½ νᵢᵀ(S + Λ_a)⁻¹νᵢ);
//! * input–output covariance (eq. 2.70): Cov[x, f_a] = S Σᵢ β_ai q_ai (S + Λ_a)⁻¹ νᵢ;
//! * covariance (eqs. 2.53–2.55): E[f_a f_b] = β_aᵀ Q β_b with
//!   Q_ij = k_a(xᵢ, m) k_b(xⱼ, m) |R|^{-½} exp(½ z_ijᵀ R⁻¹ S z_ij), R = S(Λ_a⁻¹ + Λ_b⁻¹) + I,
//!   z_ij = Λ_a⁻¹νᵢ + Λ_b⁻¹νⱼ; for a = b the expected latent variance σ_a² − tr(K_a⁻¹ Q) is added.
//!
//! Following PILCO's code, the input–output covariance is returned premultiplied by S⁻¹ (the
//! quantity the formulas give without inverting S), so chaining maps through a Gaussian needs no
//! inverse: Cov[x, g(f(x))] ≈ S · C_f · C_g.

use crate::error::{PilcoError, Result};
use crate::gp::{Gp, GpHyperparameters};
use crate::linalg::{cholesky, cholesky_logdet, cholesky_solve, Lu, Mat};
use crate::scalar::Scalar;

mod second_moment;

/// The moment-matched Gaussian of y = f(x) for x ~ N(m, S).
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianMap<T> {
    /// E\[y\] (length E).
    pub mean: Vec<T>,
    /// Cov\[y\] (E × E).
    pub cov: Mat<T>,
    /// C = S⁻¹ Cov[x, y] (D × E); see [`GaussianMap::cross_covariance`].
    pub io: Mat<T>,
}

impl<T: Scalar> GaussianMap<T> {
    /// The input–output covariance Cov[x, y] = S · C for the input covariance `s` the map was
    /// computed at; errors unless `s` is D × D for the map's input dimension D.
    pub fn cross_covariance(&self, s: &Mat<T>) -> Result<Mat<T>> {
        let d = self.io.rows();
        s.check_shape("input covariance", d, d)?;
        Ok(s.mul(&self.io))
    }
}

/// The `f64` work of moment matching a dynamics model at one input value (the O(E² N²) pair
/// sums), kept so forward-mode passes that revisit the same point with other derivative lanes
/// skip it. A cache is keyed by the input's value and the model's storage, so a stale or foreign
/// cache is recomputed rather than misused.
#[derive(Clone, Debug, Default)]
pub struct MomentCache {
    key: Vec<f64>,
    pairs: Vec<second_moment::PairMoments>,
}

/// The parts of a set of SE GPs that moment matching needs, over the scalar the caller
/// differentiates in (policy parameters are duals, dynamics-model parameters constants).
pub(crate) struct SeGpParts<'a, T> {
    /// Training inputs (N × D).
    pub inputs: &'a Mat<T>,
    /// β, one row per output (E × N).
    pub beta: &'a Mat<T>,
    /// 1/ℓ_{a,d}, one row per output (E × D).
    pub inv_lengthscales: &'a Mat<T>,
    /// σ_a² per output.
    pub signal_variance: &'a [T],
    /// (K_a + σ_ε²I)⁻¹ per output for the full predictive distribution; `None` for the mean
    /// function only (a deterministic map such as the RBF policy).
    pub inv_k: Option<&'a [Mat<f64>]>,
    /// Whether inputs, β, length-scales and signal variances are constants (only m and S carry
    /// derivatives), which allows the fast covariance evaluation of [`second_moment`].
    pub constant_basis: bool,
}

/// Errors unless `m` has length `dim` and `s` is `dim × dim` and finite.
pub(crate) fn check_gaussian<T: Scalar>(what: &str, m: &[T], s: &Mat<T>, dim: usize) -> Result<()> {
    if m.len() != dim {
        return Err(PilcoError::dim(format!("{what} mean"), dim, m.len()));
    }
    s.check_shape(&format!("{what} covariance"), dim, dim)?;
    if m.iter().chain(s.as_slice()).any(|v| !v.re().is_finite()) {
        return Err(PilcoError::invalid(
            format!("{what} mean or covariance"),
            "not finite",
        ));
    }
    Ok(())
}

/// Moment matching of N(m, S) through the SE GPs in `gp` (equations in the module doc).
pub(crate) fn moment_match_se<T: Scalar>(
    gp: &SeGpParts<'_, T>,
    m: &[T],
    s: &Mat<T>,
    cache: Option<&mut MomentCache>,
) -> Result<GaussianMap<T>> {
    let (n, d, e) = (gp.inputs.rows(), gp.inputs.cols(), gp.beta.rows());
    // νᵢ = xᵢ − m.
    let mut nu = gp.inputs.clone();
    for i in 0..n {
        for q in 0..d {
            nu[(i, q)] -= m[q];
        }
    }
    let mut mean = vec![T::zero(); e];
    let mut io = Mat::zeros(d, e);
    // log k_a(xᵢ, m) = log σ_a² − ½ νᵢᵀΛ_a⁻¹νᵢ, reused by the covariance.
    let mut log_k = Mat::zeros(e, n);
    for a in 0..e {
        let il = gp.inv_lengthscales.row(a);
        // B = Λ^{-½} S Λ^{-½} + I is SPD, and (S + Λ)⁻¹ = Λ^{-½} B⁻¹ Λ^{-½}.
        let mut b: Mat<T> = Mat::identity(d);
        for p in 0..d {
            for q in 0..d {
                b[(p, q)] += il[p] * s[(p, q)] * il[q];
            }
        }
        let lb_chol = cholesky(&b, "moment matching B = Λ^-½ S Λ^-½ + I")?;
        let mut scaled = Mat::zeros(d, n);
        for i in 0..n {
            for q in 0..d {
                scaled[(q, i)] = nu[(i, q)] * il[q];
            }
        }
        let t = cholesky_solve(&lb_chol, &scaled);
        let c = gp.signal_variance[a] * (cholesky_logdet(&lb_chol) * -0.5).exp();
        for i in 0..n {
            let mut quad = T::zero();
            let mut sq = T::zero();
            for q in 0..d {
                quad += scaled[(q, i)] * t[(q, i)];
                sq += scaled[(q, i)] * scaled[(q, i)];
            }
            log_k[(a, i)] = gp.signal_variance[a].ln() - sq * 0.5;
            let lb = (quad * -0.5).exp() * gp.beta[(a, i)] * c;
            mean[a] += lb;
            for q in 0..d {
                io[(q, a)] += lb * t[(q, i)] * il[q];
            }
        }
    }
    // Value and derivative part of ν, for the constant-basis evaluation of the covariance.
    let mut nu_re = Mat::zeros(n, d);
    for i in 0..n {
        for q in 0..d {
            nu_re[(i, q)] = nu[(i, q)].re();
        }
    }
    let eps: Vec<T> = m.iter().map(|&v| T::cst(v.re()) - v).collect();
    // The f64 pair moments depend only on the values of m and S (and on the model, identified by
    // its K⁻¹ storage): reuse them when a cache holds them for exactly this point.
    let mut key: Vec<f64> = m.iter().chain(s.as_slice()).map(|v| v.re()).collect();
    key.push(gp.inv_k.map_or(0, |k| k.as_ptr() as usize) as f64);
    let mut local = MomentCache::default();
    let cache = cache.unwrap_or(&mut local);
    let reuse = gp.constant_basis && cache.key == key && cache.pairs.len() == e * (e + 1) / 2;
    if !reuse {
        cache.key = key;
        cache.pairs.clear();
    }
    let mut pair_index = 0;
    let mut cov = Mat::zeros(e, e);
    for a in 0..e {
        for b in a..e {
            let (ila, ilb) = (gp.inv_lengthscales.row(a), gp.inv_lengthscales.row(b));
            let mut r: Mat<T> = Mat::identity(d);
            for p in 0..d {
                for q in 0..d {
                    r[(p, q)] += s[(p, q)] * (ila[q] * ila[q] + ilb[q] * ilb[q]);
                }
            }
            let r_lu: Lu<T> = Lu::new(&r, "moment matching R = S(Λa⁻¹+Λb⁻¹) + I")?;
            let det_r = r_lu.det();
            if det_r.re().is_nan() || det_r.re() <= 0.0 {
                return Err(PilcoError::invalid("moment matching det R", "not positive"));
            }
            let r_inv_s = r_lu.solve(s);
            let inv_k = gp.inv_k.filter(|_| a == b).map(|ks| &ks[a]);
            let sum = if gp.constant_basis {
                if !reuse {
                    let re = |v: &[T]| -> Vec<f64> { v.iter().map(|x| x.re()).collect() };
                    cache.pairs.push(second_moment::pair_moments(
                        &nu_re,
                        &re(ila),
                        &re(ilb),
                        &re(r_inv_s.as_slice()),
                        &re(log_k.row(a)),
                        &re(log_k.row(b)),
                        &re(gp.beta.row(a)),
                        &re(gp.beta.row(b)),
                        inv_k,
                    ));
                }
                let il = |v: &[T]| -> Vec<f64> { v.iter().map(|x| x.re()).collect() };
                second_moment::attach_derivatives(
                    &cache.pairs[pair_index],
                    &eps,
                    &il(ila),
                    &il(ilb),
                    &r_inv_s,
                )
            } else {
                second_moment::weighted_q_sum_generic(
                    &nu,
                    ila,
                    ilb,
                    &r_inv_s,
                    log_k.row(a),
                    log_k.row(b),
                    gp.beta.row(a),
                    gp.beta.row(b),
                    inv_k,
                )
            };
            let inv_sqrt_det = T::one() / det_r.sqrt();
            let mut v = sum * inv_sqrt_det - mean[a] * mean[b];
            if inv_k.is_some() {
                v += gp.signal_variance[a];
            }
            cov[(a, b)] = v;
            cov[(b, a)] = v;
            pair_index += 1;
        }
    }
    Ok(GaussianMap { mean, cov, io })
}

/// Moment matching through a GP-form predictor μ(x) = k(x)ᵀβ, σ²(x) = σ_f² − k(x)ᵀ A k(x) over
/// `basis` points (training inputs for the exact GP with A = K⁻¹; inducing inputs for FITC with
/// A = K_mm⁻¹ − Σ): the same formulas cover both.
pub(crate) fn moment_match_predictor<T: Scalar>(
    basis: &Mat<f64>,
    beta: &Mat<f64>,
    inv_k: &[Mat<f64>],
    hypers: &[GpHyperparameters],
    m: &[T],
    s: &Mat<T>,
    cache: Option<&mut MomentCache>,
) -> Result<GaussianMap<T>> {
    check_gaussian("GP input", m, s, basis.cols())?;
    let inputs = basis.lift::<T>();
    let beta = beta.lift::<T>();
    let mut inv_ls = Mat::zeros(hypers.len(), basis.cols());
    for (a, h) in hypers.iter().enumerate() {
        for (q, l) in h.log_lengthscales.iter().enumerate() {
            inv_ls[(a, q)] = T::cst((-l).exp());
        }
    }
    let signal: Vec<T> = hypers.iter().map(|h| T::cst(h.signal_variance())).collect();
    let parts = SeGpParts {
        inputs: &inputs,
        beta: &beta,
        inv_lengthscales: &inv_ls,
        signal_variance: &signal,
        inv_k: Some(inv_k),
        constant_basis: true,
    };
    moment_match_se(&parts, m, s, cache)
}

/// A probabilistic dynamics model PILCO can propagate a Gaussian state–action through: the exact
/// [`Gp`] or the sparse [`crate::sparse_gp::SparseGp`].
pub trait DynamicsModel {
    /// Input dimension (state + action).
    fn input_dim(&self) -> usize;
    /// Output dimension (state).
    fn output_dim(&self) -> usize;
    /// Latent predictive mean and variance at a known input.
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)>;
    /// Moment matching of N(m, S) through the model's predictive distribution.
    fn moment_match<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<GaussianMap<T>> {
        self.moment_match_cached(m, s, &mut MomentCache::default())
    }
    /// [`DynamicsModel::moment_match`] reusing (or filling) `cache` for the `f64` work at this
    /// value of (m, S).
    fn moment_match_cached<T: Scalar>(
        &self,
        m: &[T],
        s: &Mat<T>,
        cache: &mut MomentCache,
    ) -> Result<GaussianMap<T>>;
}

impl Gp {
    /// Moment matches x ~ N(m, S) through the GP's full predictive distribution (latent f, no
    /// observation noise): the mean, covariance and S⁻¹-premultiplied input–output covariance of
    /// f(x). Generic over [`Scalar`] so the policy gradient can differentiate through it.
    pub fn moment_match<T: Scalar>(&self, m: &[T], s: &Mat<T>) -> Result<GaussianMap<T>> {
        moment_match_predictor(
            self.inputs(),
            &self.beta,
            &self.inv_k,
            self.hyperparameters(),
            m,
            s,
            None,
        )
    }
}

impl DynamicsModel for Gp {
    fn input_dim(&self) -> usize {
        Gp::input_dim(self)
    }
    fn output_dim(&self) -> usize {
        Gp::output_dim(self)
    }
    fn predict(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        Gp::predict(self, x)
    }
    fn moment_match_cached<T: Scalar>(
        &self,
        m: &[T],
        s: &Mat<T>,
        cache: &mut MomentCache,
    ) -> Result<GaussianMap<T>> {
        let hypers = self.hyperparameters();
        moment_match_predictor(
            self.inputs(),
            &self.beta,
            &self.inv_k,
            hypers,
            m,
            s,
            Some(cache),
        )
    }
}

#[cfg(test)]
mod tests;
