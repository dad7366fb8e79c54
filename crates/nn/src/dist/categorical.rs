//! Categorical distribution over the last axis, with straight-through one-hot samples (the
//! discrete latents of DreamerV2/V3).

use crate::{straight_through, Tensor, Var};

/// `Categorical(softmax(logits))` over the last axis.
#[derive(Clone, Copy)]
pub struct Categorical<'t> {
    /// Logits `[.., k]`.
    pub logits: Var<'t>,
}

impl<'t> Categorical<'t> {
    /// A categorical from logits.
    pub fn new(logits: Var<'t>) -> Self {
        Categorical { logits }
    }

    /// Class probabilities.
    pub fn probs(&self) -> Var<'t> {
        self.logits.softmax()
    }

    /// `ln p(x)` for one-hot `x` per row.
    ///
    /// # Shapes
    /// `x: [.., k]` → `[..]`.
    pub fn log_prob(&self, one_hot: &Tensor) -> Var<'t> {
        let lp = self.logits.log_softmax() * self.logits.tape().constant(one_hot.clone());
        lp.sum_axis(lp.shape().rank() - 1)
    }

    /// `−Σ p ln p` per row.
    pub fn entropy(&self) -> Var<'t> {
        let e = self.probs() * self.logits.log_softmax();
        e.sum_axis(e.shape().rank() - 1) * -1.0
    }

    /// Samples one class per row by inverting the CDF at `uniform` (one value in `[0, 1)` per
    /// row) and returns the one-hot sample with the straight-through gradient of the
    /// probabilities.
    ///
    /// # Panics
    /// If there is not one uniform value per row.
    #[track_caller]
    pub fn sample_straight_through(&self, uniform: &[f32]) -> Var<'t> {
        let probs = self.probs();
        let p = probs.value();
        let k = p.shape().last();
        assert_eq!(
            uniform.len(),
            p.shape().rows(),
            "Categorical: {} uniforms for shape {:?}",
            uniform.len(),
            p.shape()
        );
        let idx: Vec<usize> = p
            .data()
            .chunks_exact(k)
            .zip(uniform)
            .map(|(row, &u)| {
                let mut c = 0.0;
                row.iter()
                    .position(|&q| {
                        c += q;
                        u < c
                    })
                    .unwrap_or(k - 1)
            })
            .collect();
        let hard = Tensor::one_hot(&idx, p.shape().without(p.shape().rank() - 1), k);
        straight_through(probs.tape().constant(hard), probs)
    }

    /// The most likely class per row, one-hot (a constant).
    pub fn mode(&self) -> Tensor {
        let l = self.logits.value();
        let k = l.shape().last();
        let idx: Vec<usize> = l
            .data()
            .chunks_exact(k)
            .map(|row| {
                row.iter()
                    .enumerate()
                    .fold(
                        (0, f32::NEG_INFINITY),
                        |b, (i, &v)| if v > b.1 { (i, v) } else { b },
                    )
                    .0
            })
            .collect();
        Tensor::one_hot(&idx, l.shape().without(l.shape().rank() - 1), k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;
    use crate::tape;

    #[test]
    fn sample_entropy_and_straight_through_gradient() {
        let t = tape();
        let logits = t.leaf(Tensor::from_vec(vec![0.0, 0.0, 0.0, 0.0, 3.0, 0.0], [2, 3]));
        let d = Categorical::new(logits);
        let s = d.sample_straight_through(&[0.5, 0.99]);
        assert_eq!(s.value().data(), &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((d.entropy().value().data()[0] - 3f32.ln()).abs() < 1e-6);
        assert_eq!(d.mode().data()[3..], [0.0, 1.0, 0.0]);
        let g = t.backward(s.slice_last(1, 1).sum()).unwrap();
        // The gradient is that of p₁ = softmax(l)₁: p₁(δ₁ⱼ − pⱼ), 2/9 and −1/9 on the first row.
        let gl = g.wrt(logits).unwrap().data();
        assert!((gl[1] - 2.0 / 9.0).abs() < 1e-6 && (gl[0] + 1.0 / 9.0).abs() < 1e-6);
    }

    #[test]
    fn grad_of_log_prob_and_entropy() {
        let x = Tensor::one_hot(&[1, 0, 2], [3], 3);
        assert_grads(&[rand_tensor(&[3, 3], -2.0, 2.0, 1)], |v| {
            Categorical::new(v[0]).log_prob(&x)
        });
        assert_grads(&[rand_tensor(&[3, 3], -2.0, 2.0, 2)], |v| {
            Categorical::new(v[0]).entropy()
        });
    }
}
