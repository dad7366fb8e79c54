//! A column range `[start, start+len)` of the last axis; `split` is several slices.
//!
//! Derivative: the output gradient is written into the sliced columns, zeros elsewhere.

use crate::{Op, Tensor, Var};

/// Slice of the last axis.
pub struct SliceLast {
    /// First column.
    pub start: usize,
    /// Number of columns.
    pub len: usize,
}

impl Op for SliceLast {
    fn name(&self) -> &'static str {
        "slice_last"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = x[0].shape();
        let w = s.last();
        assert!(
            s.rank() > 0 && self.start + self.len <= w,
            "op `slice_last`: columns {}..{} of shape {s:?}",
            self.start,
            self.start + self.len
        );
        let rows = s.rows();
        let mut out = Vec::with_capacity(rows * self.len);
        for r in 0..rows {
            out.extend_from_slice(&x[0].data()[r * w + self.start..][..self.len]);
        }
        Tensor::from_vec(out, s.with_dim(s.rank() - 1, self.len))
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let s = x[0].shape();
        let w = s.last();
        let mut gx = vec![0.0; s.numel()];
        for r in 0..s.rows() {
            gx[r * w + self.start..][..self.len]
                .copy_from_slice(&g.data()[r * self.len..][..self.len]);
        }
        vec![Some(Tensor::from_vec(gx, s))]
    }
}

impl<'t> Var<'t> {
    /// Columns `start..start+len` of the last axis.
    ///
    /// # Panics
    /// If the range exceeds the last axis.
    #[track_caller]
    pub fn slice_last(self, start: usize, len: usize) -> Var<'t> {
        self.apply(SliceLast { start, len }, &[])
    }

    /// Splits the last axis into consecutive pieces of the given widths.
    ///
    /// # Panics
    /// If the widths do not add up to the last dimension.
    #[track_caller]
    pub fn split_last(self, widths: &[usize]) -> Vec<Var<'t>> {
        let total: usize = widths.iter().sum();
        assert_eq!(
            total,
            self.shape().last(),
            "op `split_last`: widths {widths:?} for shape {:?}",
            self.shape()
        );
        let mut start = 0;
        widths
            .iter()
            .map(|&w| {
                let v = self.slice_last(start, w);
                start += w;
                v
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;
    use crate::ops::concat::concat;

    #[test]
    fn grad_slice_and_split() {
        let x = rand_tensor(&[3, 7], -1.0, 1.0, 1);
        assert_grads(std::slice::from_ref(&x), |v| v[0].slice_last(2, 3));
        // Splitting then concatenating in another order exercises gradient accumulation.
        assert_grads(&[x], |v| {
            let p = v[0].split_last(&[2, 4, 1]);
            concat(&[p[2], p[0], p[1].square()])
        });
    }
}
