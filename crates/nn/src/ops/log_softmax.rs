//! Log-softmax over the last axis.
//!
//! Derivative: for `y = x − logsumexp(x)` per row, `∂L/∂x = G − softmax(x)·Σ G = G − eʸ·Σ G`.

use crate::{Op, Tensor, Var};

/// Log-softmax along the last axis.
pub struct LogSoftmax;

impl Op for LogSoftmax {
    fn name(&self) -> &'static str {
        "log_softmax"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let n = x[0].shape().last();
        let mut y = Vec::with_capacity(x[0].numel());
        for row in x[0].data().chunks_exact(n) {
            let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let lse = m + row.iter().map(|v| (v - m).exp()).sum::<f32>().ln();
            y.extend(row.iter().map(|v| v - lse));
        }
        Tensor::from_vec(y, x[0].shape())
    }
    fn backward(&self, x: &[&Tensor], y: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let n = x[0].shape().last();
        let mut gx = Vec::with_capacity(y.numel());
        for (yr, gr) in y.data().chunks_exact(n).zip(g.data().chunks_exact(n)) {
            let s: f32 = gr.iter().sum();
            gx.extend(yr.iter().zip(gr).map(|(y, g)| g - y.exp() * s));
        }
        vec![Some(Tensor::from_vec(gx, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// Log-softmax along the last axis (stable for large logits).
    pub fn log_softmax(self) -> Var<'t> {
        self.apply(LogSoftmax, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_and_stability() {
        assert_grads(&[rand_tensor(&[3, 6], -3.0, 3.0, 1)], |v| {
            v[0].log_softmax()
        });
        let t = crate::tape();
        let y = t
            .constant(crate::Tensor::from_vec(vec![1000.0, 0.0], [1, 2]))
            .log_softmax()
            .value();
        assert!(y.data()[0].abs() < 1e-6 && (y.data()[1] + 1000.0).abs() < 1e-3);
    }
}
