//! Transpose of the last two axes (batched over leading axes).
//!
//! Derivative: the gradient is transposed back.

use crate::{Op, Shape, Tensor, Var};

/// Copies `x` (`batch` matrices of `r×c`) into their transposes.
pub(crate) fn transpose_data(x: &[f32], batch: usize, r: usize, c: usize) -> Vec<f32> {
    let mut out = vec![0.0; x.len()];
    for b in 0..batch {
        let (src, dst) = (&x[b * r * c..][..r * c], &mut out[b * r * c..][..r * c]);
        for i in 0..r {
            for j in 0..c {
                dst[j * r + i] = src[i * c + j];
            }
        }
    }
    out
}

fn transposed(s: Shape) -> (Shape, usize, usize, usize) {
    let n = s.rank();
    assert!(n >= 2, "op `transpose`: needs rank ≥ 2, got {s:?}");
    let (r, c) = (s.dims()[n - 2], s.dims()[n - 1]);
    let t = s.with_dim(n - 2, c).with_dim(n - 1, r);
    (t, s.numel() / (r * c).max(1), r, c)
}

/// Swaps the last two axes.
pub struct Transpose;

impl Op for Transpose {
    fn name(&self) -> &'static str {
        "transpose"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (t, b, r, c) = transposed(x[0].shape());
        Tensor::from_vec(transpose_data(x[0].data(), b, r, c), t)
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let (_, b, r, c) = transposed(x[0].shape());
        vec![Some(Tensor::from_vec(
            transpose_data(g.data(), b, c, r),
            x[0].shape(),
        ))]
    }
}

impl<'t> Var<'t> {
    /// Swaps the last two axes.
    ///
    /// # Panics
    /// If the rank is below 2.
    #[track_caller]
    pub fn transpose(self) -> Var<'t> {
        self.apply(Transpose, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_batched_transpose() {
        assert_grads(&[rand_tensor(&[2, 3, 5], -1.0, 1.0, 1)], |v| {
            v[0].transpose()
        });
    }
}
