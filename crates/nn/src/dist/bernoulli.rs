//! Bernoulli distribution parameterised by logits (e.g. episode continuation).

use crate::{Tensor, Var};

/// `Bernoulli(σ(logits))`, elementwise.
#[derive(Clone, Copy)]
pub struct Bernoulli<'t> {
    /// Logits.
    pub logits: Var<'t>,
}

impl<'t> Bernoulli<'t> {
    /// A Bernoulli from logits.
    pub fn new(logits: Var<'t>) -> Self {
        Bernoulli { logits }
    }

    /// `x·l − softplus(l)` elementwise (minus the binary cross-entropy), for `x ∈ {0, 1}` and
    /// for soft targets `x ∈ [0, 1]` (the cross-entropy against Bernoulli(x)).
    pub fn log_prob(&self, x: &Tensor) -> Var<'t> {
        let xv = self.logits.tape().constant(x.clone());
        xv * self.logits - self.logits.softplus()
    }

    /// `softplus(l) − l·σ(l)` elementwise.
    pub fn entropy(&self) -> Var<'t> {
        self.logits.softplus() - self.logits * self.logits.sigmoid()
    }

    /// The mean `σ(l)`.
    pub fn mean(&self) -> Var<'t> {
        self.logits.sigmoid()
    }

    /// The mode: 1 where `l > 0`, else 0 (a constant).
    pub fn mode(&self) -> Tensor {
        self.logits.value().map(|l| if l > 0.0 { 1.0 } else { 0.0 })
    }

    /// A sample from uniform noise in `[0, 1)`: 1 where `u < σ(l)`.
    pub fn sample(&self, uniform: &Tensor) -> Tensor {
        self.mean()
            .value()
            .zip_map(uniform, |p, u| if u < p { 1.0 } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;
    use crate::tape;

    #[test]
    fn log_prob_and_entropy_values() {
        let t = tape();
        let d = Bernoulli::new(t.constant(Tensor::from_vec(vec![0.0, 2.0], [2])));
        let lp = d.log_prob(&Tensor::from_vec(vec![1.0, 0.0], [2])).value();
        assert!((lp.data()[0] - 0.5f32.ln()).abs() < 1e-6);
        let p = 1.0 / (1.0 + (-2.0f32).exp());
        assert!((lp.data()[1] - (1.0 - p).ln()).abs() < 1e-6);
        let h = d.entropy().value();
        assert!((h.data()[1] + p * p.ln() + (1.0 - p) * (1.0 - p).ln()).abs() < 1e-6);
        assert_eq!(d.mode().data(), &[0.0, 1.0]);
    }

    #[test]
    fn grad_of_log_prob() {
        let x = rand_tensor(&[3, 2], 0.0, 1.0, 1).map(|v| if v > 0.5 { 1.0 } else { 0.0 });
        assert_grads(&[rand_tensor(&[3, 2], -2.0, 2.0, 2)], |v| {
            Bernoulli::new(v[0]).log_prob(&x)
        });
    }
}
