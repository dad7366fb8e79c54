//! Reshape: the same values seen with another shape (no copy).
//!
//! Derivative: the gradient is reshaped back.

use crate::{Op, Shape, Tensor, Var};

/// View with another shape.
pub struct Reshape {
    /// Target shape.
    pub shape: Shape,
}

impl Op for Reshape {
    fn name(&self) -> &'static str {
        "reshape"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        assert_eq!(
            x[0].numel(),
            self.shape.numel(),
            "op `reshape`: cannot view {:?} as {:?}",
            x[0].shape(),
            self.shape
        );
        x[0].reshape(self.shape)
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        vec![Some(g.reshape(x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// The same values with another shape.
    ///
    /// # Panics
    /// If the element counts differ.
    #[track_caller]
    pub fn reshape(self, shape: impl Into<Shape>) -> Var<'t> {
        self.apply(
            Reshape {
                shape: shape.into(),
            },
            &[],
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_through_reshape() {
        let x = rand_tensor(&[2, 6], -1.0, 1.0, 1);
        assert_grads(&[x], |v| v[0].reshape([3, 4]).square().reshape([12]));
    }
}
