//! Means: of all elements, or along one axis (which is removed).
//!
//! Derivative: ∂(1/n Σᵢ xᵢ)/∂xⱼ = 1/n.

use super::sum::{expand_axis, split_at_axis, sum_axis_data};
use crate::{Op, Tensor, Var};

/// Mean of all elements (a scalar) or along one axis.
pub struct Mean {
    /// `None` averages everything.
    pub axis: Option<usize>,
}

impl Op for Mean {
    fn name(&self) -> &'static str {
        "mean"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        match self.axis {
            None => Tensor::scalar((x[0].sum_all() / x[0].numel().max(1) as f64) as f32),
            Some(a) => {
                let (o, d, i) = split_at_axis("mean", x[0].shape(), a);
                let mut s = sum_axis_data(x[0].data(), o, d, i);
                s.iter_mut().for_each(|v| *v /= d as f32);
                Tensor::from_vec(s, x[0].shape().without(a))
            }
        }
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let gx = match self.axis {
            None => Tensor::full(x[0].shape(), g.item() / x[0].numel().max(1) as f32),
            Some(a) => {
                let (o, d, i) = split_at_axis("mean", x[0].shape(), a);
                Tensor::from_vec(expand_axis(g.data(), o, d, i, 1.0 / d as f32), x[0].shape())
            }
        };
        vec![Some(gx)]
    }
}

impl<'t> Var<'t> {
    /// Mean of all elements, as a scalar.
    pub fn mean(self) -> Var<'t> {
        self.apply(Mean { axis: None }, &[])
    }

    /// Mean along `axis`, which is removed from the shape.
    ///
    /// # Panics
    /// If `axis` is out of range.
    #[track_caller]
    pub fn mean_axis(self, axis: usize) -> Var<'t> {
        self.apply(Mean { axis: Some(axis) }, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_all_and_each_axis() {
        let x = rand_tensor(&[3, 1, 5], -1.0, 1.0, 2);
        assert_grads(std::slice::from_ref(&x), |v| v[0].mean());
        for axis in 0..3 {
            assert_grads(std::slice::from_ref(&x), |v| v[0].mean_axis(axis));
        }
    }
}
