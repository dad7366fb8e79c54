//! A small deterministic L-BFGS minimiser (Nocedal & Wright, *Numerical Optimization*, Alg. 7.4/7.5)
//! with a backtracking Armijo line search. PILCO uses quasi-Newton optimisation both for the GP
//! hyperparameters (on the log-parameters) and for the policy parameters (thesis §3.5); both
//! objectives are smooth and cheap to differentiate, so no stochasticity is needed.

use crate::error::{PilcoError, Result};

/// Settings of [`minimize_lbfgs`].
#[derive(Clone, Debug, PartialEq)]
pub struct LbfgsConfig {
    /// Maximum number of iterations (line searches).
    pub max_iters: usize,
    /// Number of curvature pairs kept.
    pub memory: usize,
    /// Stop when the gradient's infinity norm falls below this.
    pub grad_tol: f64,
    /// Stop when an iteration lowers the objective by less than `f_tol · max(1, |f|)`.
    pub f_tol: f64,
}

impl Default for LbfgsConfig {
    fn default() -> Self {
        Self {
            max_iters: 100,
            memory: 10,
            grad_tol: 1e-6,
            f_tol: 1e-10,
        }
    }
}

/// The outcome of [`minimize_lbfgs`].
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// The best point found.
    pub x: Vec<f64>,
    /// The objective there.
    pub value: f64,
    /// Iterations taken.
    pub iters: usize,
}

/// Minimises `objective` (returning value and gradient) from `x0`.
///
/// A point where the objective errors or is not finite is treated as infinitely bad, so the line
/// search backs away from it (e.g. hyperparameters that make a kernel matrix numerically singular).
/// Errors only when the objective fails at `x0` itself.
pub fn minimize_lbfgs<F>(mut objective: F, x0: &[f64], config: &LbfgsConfig) -> Result<Minimum>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    let n = x0.len();
    let mut x = x0.to_vec();
    let (mut f, mut g) = objective(&x)?;
    if g.len() != n {
        return Err(PilcoError::dim("objective gradient length", n, g.len()));
    }
    if !f.is_finite() || g.iter().any(|v| !v.is_finite()) {
        return Err(PilcoError::invalid("objective at x0", "not finite"));
    }
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut iters = 0;
    while iters < config.max_iters {
        if g.iter().fold(0.0f64, |m, v| m.max(v.abs())) < config.grad_tol {
            break;
        }
        iters += 1;
        let mut d = two_loop_direction(&g, &s_hist, &y_hist);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 {
            // The curvature memory produced an ascent direction: restart from steepest descent.
            s_hist.clear();
            y_hist.clear();
            d = g.iter().map(|v| -v).collect();
            slope = -dot(&g, &g);
        }
        // Without curvature information the step size is unknown; a unit-length first step keeps
        // the first trial point at a sensible distance whatever the gradient's scale.
        let mut step = if s_hist.is_empty() {
            1.0 / norm(&d).max(1e-12)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..40 {
            let trial: Vec<f64> = x.iter().zip(&d).map(|(xi, di)| xi + step * di).collect();
            if let Ok((ft, gt)) = objective(&trial) {
                let finite = ft.is_finite() && gt.len() == n && gt.iter().all(|v| v.is_finite());
                if finite && ft <= f + 1e-4 * step * slope {
                    accepted = Some((trial, ft, gt));
                    break;
                }
            }
            step *= 0.5;
        }
        let Some((x_new, f_new, g_new)) = accepted else {
            break;
        };
        let s: Vec<f64> = x_new.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        // Only pairs with positive curvature keep the inverse-Hessian estimate positive definite.
        if dot(&s, &y) > 1e-12 * norm(&s) * norm(&y) {
            if s_hist.len() == config.memory.max(1) {
                s_hist.remove(0);
                y_hist.remove(0);
            }
            s_hist.push(s);
            y_hist.push(y);
        }
        let decrease = f - f_new;
        x = x_new;
        f = f_new;
        g = g_new;
        if decrease < config.f_tol * f.abs().max(1.0) {
            break;
        }
    }
    Ok(Minimum { x, value: f, iters })
}

/// The L-BFGS two-loop recursion: −H g with H the limited-memory inverse-Hessian estimate.
fn two_loop_direction(g: &[f64], s_hist: &[Vec<f64>], y_hist: &[Vec<f64>]) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut alphas = Vec::with_capacity(s_hist.len());
    for (s, y) in s_hist.iter().zip(y_hist).rev() {
        let rho = 1.0 / dot(y, s);
        let a = rho * dot(s, &q);
        for (qi, yi) in q.iter_mut().zip(y) {
            *qi -= a * yi;
        }
        alphas.push((rho, a));
    }
    if let (Some(s), Some(y)) = (s_hist.last(), y_hist.last()) {
        let gamma = dot(s, y) / dot(y, y);
        for qi in &mut q {
            *qi *= gamma;
        }
    }
    for ((s, y), (rho, a)) in s_hist.iter().zip(y_hist).zip(alphas.into_iter().rev()) {
        let b = rho * dot(y, &q);
        for (qi, si) in q.iter_mut().zip(s) {
            *qi += (a - b) * si;
        }
    }
    q.iter().map(|v| -v).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L-BFGS finds the minimum of the Rosenbrock function from the textbook start (−1.2, 1).
    #[test]
    fn lbfgs_minimises_rosenbrock() {
        let rosen = |x: &[f64]| -> Result<(f64, Vec<f64>)> {
            let (a, b) = (x[0], x[1]);
            let f = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
            let g = vec![
                -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                200.0 * (b - a * a),
            ];
            Ok((f, g))
        };
        let cfg = LbfgsConfig {
            max_iters: 500,
            ..LbfgsConfig::default()
        };
        let m = minimize_lbfgs(rosen, &[-1.2, 1.0], &cfg).unwrap();
        assert!(
            (m.x[0] - 1.0).abs() < 1e-4 && (m.x[1] - 1.0).abs() < 1e-4,
            "{:?}",
            m
        );
    }
}
