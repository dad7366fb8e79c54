//! Sums: of all elements, or along one axis (which is removed).
//!
//! Derivative: ∂(Σᵢ xᵢ)/∂xⱼ = 1, so the gradient is the output gradient broadcast back over the
//! summed elements.

use crate::{Op, Shape, Tensor, Var};

/// `[outer, d, inner]` view of `s` around `axis`.
pub(crate) fn split_at_axis(op: &str, s: Shape, axis: usize) -> (usize, usize, usize) {
    assert!(
        axis < s.rank(),
        "op `{op}`: axis {axis} out of range for shape {s:?}"
    );
    let d = s.dims();
    (
        d[..axis].iter().product(),
        d[axis],
        d[axis + 1..].iter().product(),
    )
}

/// Sums `x` along `axis` of its `[outer, d, inner]` view.
pub(crate) fn sum_axis_data(x: &[f32], outer: usize, d: usize, inner: usize) -> Vec<f32> {
    if inner == 1 {
        // The same additions in the same order, several rows side by side.
        return crate::kernels::row_sums::row_sums(x, outer, d);
    }
    let mut out = vec![0.0f32; outer * inner];
    for o in 0..outer {
        let dst = &mut out[o * inner..(o + 1) * inner];
        for k in 0..d {
            let src = &x[(o * d + k) * inner..][..inner];
            for (a, b) in dst.iter_mut().zip(src) {
                *a += b;
            }
        }
    }
    out
}

/// Broadcasts `g` (shape `[outer, inner]`) back to `[outer, d, inner]`, times `scale`.
pub(crate) fn expand_axis(g: &[f32], outer: usize, d: usize, inner: usize, scale: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(outer * d * inner);
    for o in 0..outer {
        let src = &g[o * inner..(o + 1) * inner];
        for _ in 0..d {
            out.extend(src.iter().map(|v| v * scale));
        }
    }
    out
}

/// Sum of all elements (a scalar) or along one axis.
pub struct Sum {
    /// `None` sums everything.
    pub axis: Option<usize>,
}

impl Op for Sum {
    fn name(&self) -> &'static str {
        "sum"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        match self.axis {
            None => Tensor::scalar(x[0].sum_all() as f32),
            Some(a) => {
                let (o, d, i) = split_at_axis("sum", x[0].shape(), a);
                Tensor::from_vec(sum_axis_data(x[0].data(), o, d, i), x[0].shape().without(a))
            }
        }
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let gx = match self.axis {
            None => Tensor::full(x[0].shape(), g.item()),
            Some(a) => {
                let (o, d, i) = split_at_axis("sum", x[0].shape(), a);
                Tensor::from_vec(expand_axis(g.data(), o, d, i, 1.0), x[0].shape())
            }
        };
        vec![Some(gx)]
    }
}

impl<'t> Var<'t> {
    /// Sum of all elements, as a scalar.
    pub fn sum(self) -> Var<'t> {
        self.apply(Sum { axis: None }, &[])
    }

    /// Sum along `axis`, which is removed from the shape.
    ///
    /// # Panics
    /// If `axis` is out of range.
    #[track_caller]
    pub fn sum_axis(self, axis: usize) -> Var<'t> {
        self.apply(Sum { axis: Some(axis) }, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_all_and_each_axis() {
        let x = rand_tensor(&[2, 3, 4], -1.0, 1.0, 1);
        assert_grads(std::slice::from_ref(&x), |v| v[0].sum());
        for axis in 0..3 {
            assert_grads(std::slice::from_ref(&x), |v| v[0].sum_axis(axis));
        }
    }

    #[test]
    fn values_along_axis() {
        let t = crate::tape();
        let x = t.constant(crate::Tensor::from_vec(
            vec![1., 2., 3., 4., 5., 6.],
            [2, 3],
        ));
        assert_eq!(x.sum_axis(0).value().data(), &[5., 7., 9.]);
        assert_eq!(x.sum_axis(1).value().data(), &[6., 15.]);
        assert_eq!(x.sum().item(), 21.0);
    }
}
