//! Concatenation along the last axis.
//!
//! Derivative: each input receives its own column block of the output gradient.

use crate::{Op, Tensor, Var};

/// Concatenates inputs with equal leading dimensions along the last axis.
pub struct Concat {
    widths: Vec<usize>,
}

impl Op for Concat {
    fn name(&self) -> &'static str {
        "concat"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s0 = x[0].shape();
        let rows = s0.rows();
        for t in x {
            assert!(
                t.shape().rank() == s0.rank()
                    && t.dims()[..s0.rank() - 1] == s0.dims()[..s0.rank() - 1],
                "op `concat`: shapes {:?} do not agree except in the last axis",
                x.iter().map(|t| t.shape()).collect::<Vec<_>>()
            );
        }
        self.widths = x.iter().map(|t| t.shape().last()).collect();
        let total: usize = self.widths.iter().sum();
        let mut out = Vec::with_capacity(rows * total);
        for r in 0..rows {
            for (t, &w) in x.iter().zip(&self.widths) {
                out.extend_from_slice(&t.data()[r * w..(r + 1) * w]);
            }
        }
        Tensor::from_vec(out, s0.with_dim(s0.rank() - 1, total))
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let total: usize = self.widths.iter().sum();
        let rows = g.numel() / total.max(1);
        let mut off = 0;
        let mut out = Vec::with_capacity(x.len());
        for (k, &w) in self.widths.iter().enumerate() {
            if needs[k] {
                let mut d = Vec::with_capacity(rows * w);
                for r in 0..rows {
                    d.extend_from_slice(&g.data()[r * total + off..][..w]);
                }
                out.push(Some(Tensor::from_vec(d, x[k].shape())));
            } else {
                out.push(None);
            }
            off += w;
        }
        out
    }
}

/// Concatenates `parts` along the last axis.
///
/// # Panics
/// If `parts` is empty or the leading dimensions differ.
#[track_caller]
pub fn concat<'t>(parts: &[Var<'t>]) -> Var<'t> {
    assert!(!parts.is_empty(), "op `concat`: no inputs");
    parts[0].tape().apply(Concat { widths: Vec::new() }, parts)
}

#[cfg(test)]
mod tests {
    use super::concat;
    use crate::gradcheck::*;

    #[test]
    fn grad_three_parts() {
        let a = rand_tensor(&[2, 3, 2], -1.0, 1.0, 1);
        let b = rand_tensor(&[2, 3, 5], -1.0, 1.0, 2);
        let c = rand_tensor(&[2, 3, 1], -1.0, 1.0, 3);
        assert_grads(&[a, b, c], |v| concat(v));
    }
}
