//! Picks one element per row of the last axis: `y[r] = x[r, idx[r]]`.
//!
//! Derivative: `∂L/∂x[r, j] = G[r]` if `j = idx[r]`, else 0.

use crate::{Op, Tensor, Var};

/// Gather along the last axis with constant indices (one per row).
pub struct GatherLast {
    indices: Vec<usize>,
}

impl Op for GatherLast {
    fn name(&self) -> &'static str {
        "gather_last"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = x[0].shape();
        let n = s.last();
        assert_eq!(
            self.indices.len(),
            s.rows(),
            "op `gather_last`: {} indices for shape {s:?}",
            self.indices.len()
        );
        let data = self
            .indices
            .iter()
            .enumerate()
            .map(|(r, &i)| {
                assert!(
                    i < n,
                    "op `gather_last`: index {i} out of range for shape {s:?}"
                );
                x[0].data()[r * n + i]
            })
            .collect();
        Tensor::from_vec(data, s.without(s.rank() - 1))
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let n = x[0].shape().last();
        let mut gx = vec![0.0; x[0].numel()];
        for (r, (&i, &gv)) in self.indices.iter().zip(g.data()).enumerate() {
            gx[r * n + i] = gv;
        }
        vec![Some(Tensor::from_vec(gx, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// `y[r] = self[r, indices[r]]` over the `[rows, n]` view; the last axis is removed.
    ///
    /// # Panics
    /// If there is not one index per row or an index is out of range.
    #[track_caller]
    pub fn gather_last(self, indices: &[usize]) -> Var<'t> {
        self.apply(
            GatherLast {
                indices: indices.to_vec(),
            },
            &[],
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_and_values() {
        let x = rand_tensor(&[4, 3], -1.0, 1.0, 1);
        let idx = [2, 0, 1, 2];
        assert_grads(std::slice::from_ref(&x), |v| v[0].gather_last(&idx));
        let t = crate::tape();
        let y = t.constant(x.clone()).gather_last(&idx).value();
        assert_eq!(y.data()[1], x.data()[3]);
    }
}
