//! Maximum along one axis (which is removed).
//!
//! Derivative: ∂ maxᵢ xᵢ / ∂xⱼ = 1 if j is the (first) arg-max, else 0.

use super::sum::split_at_axis;
use crate::{Op, Tensor, Var};

/// Maximum along an axis; keeps the arg-max for backward.
pub struct MaxAxis {
    /// The reduced axis.
    pub axis: usize,
    argmax: Vec<usize>,
}

impl Op for MaxAxis {
    fn name(&self) -> &'static str {
        "max_axis"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (outer, d, inner) = split_at_axis("max_axis", x[0].shape(), self.axis);
        assert!(
            d > 0,
            "op `max_axis`: empty axis in shape {:?}",
            x[0].shape()
        );
        let xd = x[0].data();
        let mut out = Vec::with_capacity(outer * inner);
        self.argmax = Vec::with_capacity(outer * inner);
        for o in 0..outer {
            for i in 0..inner {
                let (mut best, mut bk) = (f32::NEG_INFINITY, 0);
                for k in 0..d {
                    let v = xd[(o * d + k) * inner + i];
                    if v > best {
                        best = v;
                        bk = k;
                    }
                }
                out.push(best);
                self.argmax.push((o * d + bk) * inner + i);
            }
        }
        Tensor::from_vec(out, x[0].shape().without(self.axis))
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let mut gx = vec![0.0; x[0].numel()];
        for (&idx, &gv) in self.argmax.iter().zip(g.data()) {
            gx[idx] += gv;
        }
        vec![Some(Tensor::from_vec(gx, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// Maximum along `axis`, which is removed from the shape.
    ///
    /// # Panics
    /// If `axis` is out of range or empty.
    #[track_caller]
    pub fn max_axis(self, axis: usize) -> Var<'t> {
        self.apply(
            MaxAxis {
                axis,
                argmax: Vec::new(),
            },
            &[],
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_each_axis() {
        // Distinct, well separated values keep the arg-max stable under the ±ε perturbation.
        let n = 2 * 3 * 5;
        let perm: Vec<f32> = (0..n).map(|i| ((i * 7) % n) as f32 * 0.1).collect();
        let x = crate::Tensor::from_vec(perm, [2, 3, 5]);
        for axis in 0..3 {
            assert_grads(std::slice::from_ref(&x), |v| v[0].max_axis(axis));
        }
    }
}
