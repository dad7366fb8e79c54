//! `a − b` with broadcasting.
//!
//! Derivative: ∂(a−b)/∂a = 1, ∂(a−b)/∂b = −1, reduced over broadcast dimensions.

use super::broadcast::{broadcast_shape, reduce_to, zip_broadcast};
use crate::{Op, Tensor, Var};

/// Elementwise difference with broadcasting.
pub struct Sub;

impl Op for Sub {
    fn name(&self) -> &'static str {
        "sub"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = broadcast_shape("sub", x[0].shape(), x[1].shape());
        zip_broadcast(x[0], x[1], s, |a, b| a - b)
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let gb = needs[1].then(|| reduce_to(&g.map(|v| -v), x[1].shape()));
        vec![Some(reduce_to(g, x[0].shape())), gb]
    }
}

/// `a - b`: elementwise difference, broadcasting numpy-style.
///
/// # Panics
/// If the shapes do not broadcast.
impl<'t> std::ops::Sub for Var<'t> {
    type Output = Var<'t>;
    #[track_caller]
    fn sub(self, other: Var<'t>) -> Var<'t> {
        self.apply(Sub, &[other])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::{assert_grads, rand_tensor};

    #[test]
    fn grad_with_broadcasting() {
        let a = rand_tensor(&[4, 3], -1.0, 1.0, 1);
        for b in [
            rand_tensor(&[4, 3], -1.0, 1.0, 2),
            rand_tensor(&[1, 3], -1.0, 1.0, 3),
            rand_tensor(&[4, 1], -1.0, 1.0, 4),
        ] {
            assert_grads(&[a.clone(), b.clone()], |v| v[0] - v[1]);
            assert_grads(&[b, a.clone()], |v| v[0] - v[1]);
        }
    }
}
