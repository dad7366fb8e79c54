//! `a / b` with broadcasting.
//!
//! Derivative: ∂(a/b)/∂a = 1/b, ∂(a/b)/∂b = −a/b² = −y/b, reduced over broadcast dimensions.

use super::broadcast::{broadcast_shape, reduce_to, zip_broadcast};
use crate::{Op, Tensor, Var};

/// Elementwise quotient with broadcasting.
pub struct Div;

impl Op for Div {
    fn name(&self) -> &'static str {
        "div"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = broadcast_shape("div", x[0].shape(), x[1].shape());
        zip_broadcast(x[0], x[1], s, |a, b| a / b)
    }
    fn backward(
        &self,
        x: &[&Tensor],
        y: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let g_over_b = zip_broadcast(g, x[1], g.shape(), |g, b| g / b);
        let gb = needs[1].then(|| reduce_to(&g_over_b.zip_map(y, |gb, y| -gb * y), x[1].shape()));
        let ga = needs[0].then(|| reduce_to(&g_over_b, x[0].shape()));
        vec![ga, gb]
    }
}

/// `a / b`: elementwise quotient, broadcasting numpy-style.
///
/// # Panics
/// If the shapes do not broadcast.
impl<'t> std::ops::Div for Var<'t> {
    type Output = Var<'t>;
    #[track_caller]
    fn div(self, other: Var<'t>) -> Var<'t> {
        self.apply(Div, &[other])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::{assert_grads, rand_away_from_zero, rand_tensor};

    #[test]
    fn grad_with_broadcasting() {
        let a = rand_tensor(&[3, 4], -1.0, 1.0, 1);
        for b in [
            rand_away_from_zero(&[3, 4], 0.5, 2.0, 2),
            rand_away_from_zero(&[4], 0.5, 2.0, 3),
            rand_away_from_zero(&[3, 1], 0.5, 2.0, 4),
        ] {
            assert_grads(&[a.clone(), b], |v| v[0] / v[1]);
        }
        let b = rand_away_from_zero(&[3, 4], 0.5, 2.0, 5);
        assert_grads(&[rand_tensor(&[4], -1.0, 1.0, 6), b], |v| v[0] / v[1]);
    }
}
