//! `a ⊙ b` with broadcasting.
//!
//! Derivative: ∂(ab)/∂a = b, ∂(ab)/∂b = a, reduced over broadcast dimensions.

use super::broadcast::{broadcast_shape, reduce_to, zip_broadcast};
use crate::{Op, Tensor, Var};

/// Elementwise product with broadcasting.
pub struct Mul;

impl Op for Mul {
    fn name(&self) -> &'static str {
        "mul"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = broadcast_shape("mul", x[0].shape(), x[1].shape());
        zip_broadcast(x[0], x[1], s, |a, b| a * b)
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let ga = needs[0].then(|| {
            reduce_to(
                &zip_broadcast(g, x[1], g.shape(), |g, b| g * b),
                x[0].shape(),
            )
        });
        let gb = needs[1].then(|| {
            reduce_to(
                &zip_broadcast(g, x[0], g.shape(), |g, a| g * a),
                x[1].shape(),
            )
        });
        vec![ga, gb]
    }
}

/// `a * b`: elementwise product, broadcasting numpy-style.
///
/// # Panics
/// If the shapes do not broadcast.
impl<'t> std::ops::Mul for Var<'t> {
    type Output = Var<'t>;
    #[track_caller]
    fn mul(self, other: Var<'t>) -> Var<'t> {
        self.apply(Mul, &[other])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::{assert_grads, rand_tensor};

    #[test]
    fn grad_with_broadcasting() {
        let a = rand_tensor(&[2, 3, 5], -1.0, 1.0, 1);
        for b in [
            rand_tensor(&[2, 3, 5], -1.0, 1.0, 2),
            rand_tensor(&[5], -1.0, 1.0, 3),
            rand_tensor(&[2, 3, 1], -1.0, 1.0, 4),
            rand_tensor(&[], -1.0, 1.0, 5),
        ] {
            assert_grads(&[a.clone(), b.clone()], |v| v[0] * v[1]);
            assert_grads(&[b, a.clone()], |v| v[0] * v[1]);
        }
    }

    #[test]
    fn same_input_twice_accumulates() {
        // d(x·x)/dx = 2x: both uses of x must add up.
        let x = rand_tensor(&[3], -1.0, 1.0, 9);
        assert_grads(&[x], |v| v[0] * v[0]);
    }
}
