//! Operator syntax with scalar constants: `a + 1.0`, `a * 2.0`, `2.0 * a`; the tensor-tensor
//! operators live with their ops (`add.rs`, `mul.rs`, ...).

use std::ops;

use crate::Var;

impl<'t> ops::Add<f32> for Var<'t> {
    type Output = Var<'t>;
    fn add(self, c: f32) -> Var<'t> {
        self.add_scalar(c)
    }
}

impl<'t> ops::Sub<f32> for Var<'t> {
    type Output = Var<'t>;
    fn sub(self, c: f32) -> Var<'t> {
        self.add_scalar(-c)
    }
}

impl<'t> ops::Mul<f32> for Var<'t> {
    type Output = Var<'t>;
    fn mul(self, c: f32) -> Var<'t> {
        self.scale(c)
    }
}

impl<'t> ops::Div<f32> for Var<'t> {
    type Output = Var<'t>;
    fn div(self, c: f32) -> Var<'t> {
        self.scale(1.0 / c)
    }
}

impl<'t> ops::Mul<Var<'t>> for f32 {
    type Output = Var<'t>;
    fn mul(self, v: Var<'t>) -> Var<'t> {
        v.scale(self)
    }
}

#[cfg(test)]
mod tests {
    use crate::{tape, Tensor};

    #[test]
    fn operators_compute_expected_values() {
        let t = tape();
        let a = t.constant(Tensor::from_vec(vec![1.0, 2.0], [2]));
        let b = t.constant(Tensor::from_vec(vec![3.0, 5.0], [2]));
        let y = (a + b) * a - b / a + 1.0;
        let y = -(y * 2.0);
        // ((1+3)·1 − 3/1 + 1)·2 = 4, ((2+5)·2 − 5/2 + 1)·2 = 25
        assert_eq!(y.value().data(), &[-4.0, -25.0]);
    }
}
