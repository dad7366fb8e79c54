//! Softmax over the last axis.
//!
//! Derivative: for `y = softmax(x)` per row, `∂L/∂x = y ⊙ (G − ⟨G, y⟩)`.

use crate::{Op, Tensor, Var};

/// Row-wise softmax of `x`'s `[rows, n]` view, subtracting the row max for stability.
pub(crate) fn softmax_rows(x: &[f32], n: usize) -> Vec<f32> {
    let mut y = Vec::with_capacity(x.len());
    for row in x.chunks_exact(n) {
        let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let start = y.len();
        y.extend(row.iter().map(|v| (v - m).exp()));
        let s: f32 = y[start..].iter().sum();
        y[start..].iter_mut().for_each(|v| *v /= s);
    }
    y
}

/// Softmax along the last axis.
pub struct Softmax;

impl Op for Softmax {
    fn name(&self) -> &'static str {
        "softmax"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        Tensor::from_vec(softmax_rows(x[0].data(), x[0].shape().last()), x[0].shape())
    }
    fn backward(&self, x: &[&Tensor], y: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let n = x[0].shape().last();
        let mut gx = Vec::with_capacity(y.numel());
        for (yr, gr) in y.data().chunks_exact(n).zip(g.data().chunks_exact(n)) {
            let dot: f32 = yr.iter().zip(gr).map(|(a, b)| a * b).sum();
            gx.extend(yr.iter().zip(gr).map(|(y, g)| y * (g - dot)));
        }
        vec![Some(Tensor::from_vec(gx, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// Softmax along the last axis.
    pub fn softmax(self) -> Var<'t> {
        self.apply(Softmax, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_and_rows_sum_to_one() {
        let x = rand_tensor(&[4, 5], -3.0, 3.0, 1);
        assert_grads(std::slice::from_ref(&x), |v| v[0].softmax());
        let t = crate::tape();
        let y = t.constant(x).softmax().value();
        for row in y.data().chunks(5) {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
    }
}
