//! Selection by a constant mask: `mask ? a : b`.
//!
//! Derivative: ∂/∂a = mask, ∂/∂b = 1 − mask (the mask itself gets no gradient).

use crate::{Op, Tensor, Var};

/// `where(mask, a, b)`: elements of `a` where `mask != 0`, else of `b`. All three share a shape.
pub struct Where {
    mask: Tensor,
}

impl Op for Where {
    fn name(&self) -> &'static str {
        "where"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (a, b, m) = (x[0], x[1], &self.mask);
        assert!(
            a.shape() == b.shape() && a.shape() == m.shape(),
            "op `where`: mask {:?}, a {:?}, b {:?} must have one shape",
            m.shape(),
            a.shape(),
            b.shape()
        );
        let data = m
            .data()
            .iter()
            .zip(a.data())
            .zip(b.data())
            .map(|((&m, &a), &b)| if m != 0.0 { a } else { b })
            .collect();
        Tensor::from_vec(data, a.shape())
    }
    fn backward(&self, _: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let ga = g.zip_map(&self.mask, |g, m| if m != 0.0 { g } else { 0.0 });
        let gb = g.zip_map(&self.mask, |g, m| if m != 0.0 { 0.0 } else { g });
        vec![Some(ga), Some(gb)]
    }
}

impl<'t> Var<'t> {
    /// Elements of `self` where `mask != 0`, else of `other`.
    ///
    /// # Panics
    /// If the three shapes differ.
    #[track_caller]
    pub fn where_mask(self, mask: &Tensor, other: Var<'t>) -> Var<'t> {
        self.apply(Where { mask: mask.clone() }, &[other])
    }

    /// Multiplies by a constant mask (e.g. episode continuation flags).
    ///
    /// # Panics
    /// If the shapes do not broadcast.
    #[track_caller]
    pub fn mask(self, mask: &Tensor) -> Var<'t> {
        let m = self.tape().constant(mask.clone());
        self * m
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_routes_by_mask() {
        let mask = rand_tensor(&[4, 3], 0.0, 1.0, 1).map(|v| if v > 0.5 { 1.0 } else { 0.0 });
        let (a, b) = (
            rand_tensor(&[4, 3], -1.0, 1.0, 2),
            rand_tensor(&[4, 3], -1.0, 1.0, 3),
        );
        assert_grads(&[a, b], |v| v[0].where_mask(&mask, v[1]));
    }
}
