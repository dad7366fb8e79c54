//! Rows `[start, start+len)` of the first axis (e.g. one time step of a `[T·B, ..]` tensor).
//!
//! Derivative: the output gradient fills the selected rows, zeros elsewhere.

use crate::{GradPart, Op, Tensor, Var};

/// A block of the first axis.
pub struct SliceRows {
    /// First row.
    pub start: usize,
    /// Number of rows.
    pub len: usize,
}

impl Op for SliceRows {
    fn name(&self) -> &'static str {
        "slice_rows"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = x[0].shape();
        assert!(
            s.rank() > 0 && self.start + self.len <= s.dims()[0],
            "op `slice_rows`: rows {}..{} of shape {s:?}",
            self.start,
            self.start + self.len
        );
        let row = s.numel() / s.dims()[0].max(1);
        Tensor::from_slice(
            &x[0].data()[self.start * row..(self.start + self.len) * row],
            s.with_dim(0, self.len),
        )
    }
    fn backward(&self, x: &[&Tensor], y: &Tensor, g: &Tensor, n: &[bool]) -> Vec<Option<Tensor>> {
        GradPart::into_dense_all(self.backward_parts(x, y, g, n), x)
    }
    /// The rows' gradient goes to the tape as it is, to be added into those rows only.
    fn backward_parts(
        &self,
        _: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        _: &[bool],
    ) -> Vec<Option<GradPart>> {
        vec![Some(GradPart::Rows {
            start: self.start,
            grad: g.clone(),
        })]
    }
}

impl<'t> Var<'t> {
    /// Rows `start..start+len` of the first axis.
    ///
    /// # Panics
    /// If the range exceeds the first axis.
    #[track_caller]
    pub fn slice_rows(self, start: usize, len: usize) -> Var<'t> {
        self.apply(SliceRows { start, len }, &[])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_of_row_block() {
        assert_grads(&[rand_tensor(&[5, 2, 3], -1.0, 1.0, 1)], |v| {
            v[0].slice_rows(1, 3)
        });
    }
}
