//! Straight-through estimator: the value of `hard`, the gradient of `soft`.
//!
//! Forward `y = hard`; derivative `∂y/∂soft = 1`, `∂y/∂hard = 0`. This equals
//! `soft + stop_grad(hard − soft)` without the rounding of that sum.

use crate::{Op, Tensor, Var};

/// Straight-through op; inputs `(hard, soft)` of one shape.
pub struct StraightThrough;

impl Op for StraightThrough {
    fn name(&self) -> &'static str {
        "straight_through"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        assert_eq!(
            x[0].shape(),
            x[1].shape(),
            "op `straight_through`: hard {:?} and soft {:?}",
            x[0].shape(),
            x[1].shape()
        );
        x[0].clone()
    }
    fn backward(&self, _: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        vec![None, Some(g.clone())]
    }
}

/// The value of `hard` (e.g. a one-hot sample) with the gradient flowing into `soft` (e.g. the
/// probabilities).
///
/// # Panics
/// If the shapes differ.
#[track_caller]
pub fn straight_through<'t>(hard: Var<'t>, soft: Var<'t>) -> Var<'t> {
    hard.apply(StraightThrough, &[soft])
}

#[cfg(test)]
mod tests {
    use super::straight_through;
    use crate::{tape, Tensor};

    #[test]
    fn value_of_hard_gradient_to_soft() {
        let t = tape();
        let hard = t.leaf(Tensor::from_vec(vec![0.0, 1.0, 0.0], [3]));
        let soft = t.leaf(Tensor::from_vec(vec![0.2, 0.5, 0.3], [3]));
        let y = straight_through(hard, soft);
        assert_eq!(y.value().data(), &[0.0, 1.0, 0.0]);
        let w = t.constant(Tensor::from_vec(vec![1.0, 2.0, 3.0], [3]));
        let g = t.backward((y * w).sum()).unwrap();
        assert_eq!(g.wrt(soft).unwrap().data(), &[1.0, 2.0, 3.0]);
        assert!(g.wrt(hard).is_none());
    }
}
