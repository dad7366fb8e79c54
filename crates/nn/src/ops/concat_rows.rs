//! Concatenation along the first axis (e.g. stacking per-step `[B, ..]` outputs into `[T·B, ..]`).
//!
//! Derivative: each input receives its block of rows of the output gradient.

use crate::{Op, Tensor, Var};

/// Concatenates inputs with equal trailing dimensions along the first axis.
pub struct ConcatRows;

impl Op for ConcatRows {
    fn name(&self) -> &'static str {
        "concat_rows"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s0 = x[0].shape();
        assert!(s0.rank() > 0, "op `concat_rows`: scalar input");
        let mut rows = 0;
        for t in x {
            assert!(
                t.shape().rank() == s0.rank() && t.dims()[1..] == s0.dims()[1..],
                "op `concat_rows`: shapes {:?} and {:?}",
                s0,
                t.shape()
            );
            rows += t.dims()[0];
        }
        let mut out = Vec::with_capacity(rows * (s0.numel() / s0.dims()[0].max(1)));
        for t in x {
            out.extend_from_slice(t.data());
        }
        Tensor::from_vec(out, s0.with_dim(0, rows))
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let mut off = 0;
        x.iter()
            .zip(needs)
            .map(|(t, &need)| {
                let n = t.numel();
                let r = need.then(|| Tensor::from_slice(&g.data()[off..off + n], t.shape()));
                off += n;
                r
            })
            .collect()
    }
}

/// Concatenates `parts` along the first axis.
///
/// # Panics
/// If `parts` is empty or the trailing dimensions differ.
#[track_caller]
pub fn concat_rows<'t>(parts: &[Var<'t>]) -> Var<'t> {
    assert!(!parts.is_empty(), "op `concat_rows`: no inputs");
    parts[0].tape().apply(ConcatRows, parts)
}

#[cfg(test)]
mod tests {
    use super::concat_rows;
    use crate::gradcheck::*;

    #[test]
    fn grad_of_stacked_rows() {
        let a = rand_tensor(&[2, 3], -1.0, 1.0, 1);
        let b = rand_tensor(&[1, 3], -1.0, 1.0, 2);
        assert_grads(&[a, b], |v| concat_rows(&[v[1], v[0], v[1]]));
    }
}
