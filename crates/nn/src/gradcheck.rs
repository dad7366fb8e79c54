//! Finite-difference gradient checks, public so that crates defining their own [`Op`]s can test
//! them the same way this crate tests its ops.
//!
//! The checked scalar is `L = Σ r ⊙ f(x)` with fixed pseudo-random weights `r`, so every output
//! element contributes with a different weight. Analytic gradients come from the tape; numeric ones
//! from central differences `(L(x+ε) − L(x−ε)) / 2ε`, with `L` accumulated in f64.
//!
//! The numeric side always runs with f32 products; the analytic side runs in the caller's
//! [`crate::compute`] mode. Under bf16 (`NN_COMPUTE=bf16`, with `NN_AMX_MIN=1` so that even the
//! tests' small products take the tiles) a check therefore asks that the tape's gradients,
//! computed with bf16 products, match the exact derivative within the tolerances.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::compute::{with_compute, Compute};
use crate::{tape, Op, Tensor, Var};

/// Tolerances of a check: `|analytic − numeric| ≤ atol + rtol·|numeric|` per element.
#[derive(Clone, Copy, Debug)]
pub struct GradCheck {
    /// Finite-difference step. Default 1e-2, which balances f32 rounding against truncation.
    pub eps: f32,
    /// Absolute tolerance. Default 1e-2.
    pub atol: f32,
    /// Relative tolerance. Default 1e-2.
    pub rtol: f32,
}

impl Default for GradCheck {
    fn default() -> Self {
        GradCheck {
            eps: 1e-2,
            atol: 1e-2,
            rtol: 1e-2,
        }
    }
}

struct WeightedSum {
    r: Tensor,
}

impl Op for WeightedSum {
    fn name(&self) -> &'static str {
        "gradcheck_weighted_sum"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s: f64 = x[0]
            .data()
            .iter()
            .zip(self.r.data())
            .map(|(&a, &b)| a as f64 * b as f64)
            .sum();
        Tensor::scalar(s as f32)
    }
    fn backward(&self, _: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let gv = g.item();
        Vec::from([Some(self.r.map(|r| r * gv))])
    }
}

impl GradCheck {
    /// Checks the gradients of `f` with respect to every input at `inputs`.
    ///
    /// # Errors
    /// A message naming the input, element, analytic and numeric values at the first mismatch.
    pub fn run(
        &self,
        inputs: &[Tensor],
        f: impl for<'t> Fn(&[Var<'t>]) -> Var<'t>,
    ) -> Result<(), String> {
        let t = tape();
        let vars: Vec<Var<'_>> = inputs.iter().map(|x| t.leaf(x.clone())).collect();
        let y = f(&vars);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = Tensor::uniform(y.shape(), -1.0, 1.0, &mut rng);
        let loss = y.apply(WeightedSum { r: r.clone() }, &[]);
        let grads = t.backward(loss).map_err(|e| e.to_string())?;
        let weighted = |xs: &[Tensor]| -> f64 {
            with_compute(Compute::F32, || {
                let t = tape();
                let vars: Vec<Var<'_>> = xs.iter().map(|x| t.constant(x.clone())).collect();
                let y = f(&vars).value();
                y.data()
                    .iter()
                    .zip(r.data())
                    .map(|(&a, &b)| a as f64 * b as f64)
                    .sum()
            })
        };
        for (i, v) in vars.iter().enumerate() {
            let analytic = grads
                .wrt(*v)
                .cloned()
                .unwrap_or_else(|| Tensor::zeros(inputs[i].shape()));
            for j in 0..inputs[i].numel() {
                let mut xs = inputs.to_vec();
                let x0 = inputs[i].data()[j];
                xs[i].data_mut()[j] = x0 + self.eps;
                let lp = weighted(&xs);
                xs[i].data_mut()[j] = x0 - self.eps;
                let lm = weighted(&xs);
                let num = ((lp - lm) / (2.0 * self.eps as f64)) as f32;
                let ana = analytic.data()[j];
                if (ana - num).abs() > self.atol + self.rtol * num.abs() || !ana.is_finite() {
                    return Err(format!(
                        "input {i} element {j}: analytic {ana}, numeric {num}"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Runs [`GradCheck::default`] and panics with the mismatch; for tests.
///
/// # Panics
/// On the first gradient mismatch.
#[track_caller]
pub fn assert_grads(inputs: &[Tensor], f: impl for<'t> Fn(&[Var<'t>]) -> Var<'t>) {
    if let Err(e) = GradCheck::default().run(inputs, f) {
        panic!("gradient check failed: {e}");
    }
}

/// A seeded random tensor for tests, uniform in `[lo, hi)`.
pub fn rand_tensor(shape: &[usize], lo: f32, hi: f32, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Tensor::uniform(shape, lo, hi, &mut rng)
}

/// A seeded random tensor whose elements have magnitude in `[lo, hi)` and random sign: for ops with
/// a kink at zero (relu, abs), keeping finite differences away from it.
pub fn rand_away_from_zero(shape: &[usize], lo: f32, hi: f32, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mag = Tensor::uniform(shape, lo, hi, &mut rng);
    let sign = Tensor::uniform(shape, -1.0, 1.0, &mut rng);
    mag.zip_map(&sign, |m, s| if s < 0.0 { -m } else { m })
}

#[cfg(test)]
mod tests {
    use super::*;

    struct WrongSquare;

    impl Op for WrongSquare {
        fn name(&self) -> &'static str {
            "wrong_square"
        }
        fn forward(&mut self, x: &[&Tensor]) -> Tensor {
            x[0].map(|v| v * v)
        }
        // Deliberately off by a factor of two: the check must notice.
        fn backward(
            &self,
            x: &[&Tensor],
            _: &Tensor,
            g: &Tensor,
            _: &[bool],
        ) -> Vec<Option<Tensor>> {
            vec![Some(x[0].zip_map(g, |x, g| x * g))]
        }
    }

    #[test]
    fn detects_a_wrong_derivative() {
        let x = rand_tensor(&[4], 0.5, 1.0, 1);
        assert!(GradCheck::default()
            .run(std::slice::from_ref(&x), |v| v[0].apply(WrongSquare, &[]))
            .is_err());
        assert!(GradCheck::default().run(&[x], |v| v[0].square()).is_ok());
    }
}
