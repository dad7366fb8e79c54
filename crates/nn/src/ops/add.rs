//! `a + b` with broadcasting.
//!
//! Derivative: ∂(a+b)/∂a = 1, ∂(a+b)/∂b = 1; a broadcast input receives the gradient summed over
//! the broadcast dimensions.

use super::broadcast::{broadcast_shape, reduce_to, zip_broadcast};
use crate::{Op, Tensor, Var};

/// Elementwise sum with broadcasting.
pub struct Add;

impl Op for Add {
    fn name(&self) -> &'static str {
        "add"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = broadcast_shape("add", x[0].shape(), x[1].shape());
        zip_broadcast(x[0], x[1], s, |a, b| a + b)
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        vec![
            Some(reduce_to(g, x[0].shape())),
            Some(reduce_to(g, x[1].shape())),
        ]
    }
}

/// `a + b`: elementwise sum, broadcasting numpy-style.
///
/// # Panics
/// If the shapes do not broadcast.
impl<'t> std::ops::Add for Var<'t> {
    type Output = Var<'t>;
    #[track_caller]
    fn add(self, other: Var<'t>) -> Var<'t> {
        self.apply(Add, &[other])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::{assert_grads, rand_tensor};

    #[test]
    fn grad_same_shape_row_and_column() {
        let a = rand_tensor(&[3, 5], -1.0, 1.0, 1);
        for b in [
            rand_tensor(&[3, 5], -1.0, 1.0, 2),
            rand_tensor(&[5], -1.0, 1.0, 3),
            rand_tensor(&[3, 1], -1.0, 1.0, 4),
        ] {
            assert_grads(&[a.clone(), b], |v| v[0] + v[1]);
        }
        assert_grads(
            &[
                rand_tensor(&[1, 4], -1.0, 1.0, 5),
                rand_tensor(&[2, 3, 1], -1.0, 1.0, 6),
            ],
            |v| v[0] + v[1],
        );
    }
}
