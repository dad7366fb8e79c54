//! Fused affine map `y = x·Wᵀ + b` with `W` stored `[out, in]` (PyTorch's layout).
//!
//! Derivative: `∂L/∂x = G·W`, `∂L/∂W = Gᵀ·x`, `∂L/∂b = Σ_rows G`, where `G = ∂L/∂y` viewed as
//! `[rows, out]`. `∂L/∂W` goes to the tape as that outer product, unevaluated (see
//! [`GradPart::Outer`]).

use crate::kernels::column_sums::sum_rows;
use crate::kernels::gemm::{gemm, Trans};
use crate::threads::par_for;
use crate::{GradPart, Op, Tensor, Var};

/// `x·Wᵀ (+ b)`; inputs are `x [.., in]`, `W [out, in]` and optionally `b [out]`.
#[derive(Default)]
pub struct LinearOp {
    /// `Wᵀ [in, out]`, when the caller has it (see [`crate::Tape::transposed`]): the forward
    /// product then reads it directly instead of repacking `W`.
    pub weight_t: Option<Tensor>,
}

/// Products with at most this many rows use the tape's transposed weight: for 16 rows of a
/// 600×200 weight, repacking `W` costs a third of the product (47 µs against 35 µs), while for
/// hundreds of rows it is spread over all of them. One row is a dot-product kernel on `W` itself.
pub const SMALL_BATCH: std::ops::RangeInclusive<usize> = 2..=64;

impl Op for LinearOp {
    fn name(&self) -> &'static str {
        "linear"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (xs, ws) = (x[0].shape(), x[1].shape());
        assert!(
            ws.rank() == 2 && xs.rank() >= 1 && xs.last() == ws.dims()[1],
            "op `linear`: x {xs:?} with weight {ws:?}"
        );
        let (rows, d_in, d_out) = (xs.rows(), ws.dims()[1], ws.dims()[0]);
        let mut y = vec![0.0; rows * d_out];
        if let Some(b) = x.get(2) {
            assert_eq!(
                b.numel(),
                d_out,
                "op `linear`: bias {:?} for weight {ws:?}",
                b.shape()
            );
            for row in y.chunks_exact_mut(d_out) {
                row.copy_from_slice(b.data());
            }
        }
        let (xd, acc) = (x[0].data(), x.len() > 2);
        let par = par_for(2 * rows * d_in * d_out);
        let (w, tw) = match &self.weight_t {
            Some(wt) => (wt.data(), Trans::No),
            None => (x[1].data(), Trans::Yes),
        };
        gemm(&mut y, xd, Trans::No, w, tw, rows, d_in, d_out, acc, par);
        Tensor::from_vec(y, xs.with_dim(xs.rank() - 1, d_out))
    }
    fn backward(
        &self,
        x: &[&Tensor],
        y: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        GradPart::into_dense_all(self.backward_parts(x, y, g, needs), x)
    }
    /// `∂W` is returned as the outer product `Gᵀ·x` for the tape to sum over all uses of `W`.
    fn backward_parts(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<GradPart>> {
        let ws = x[1].shape();
        let (rows, d_in, d_out) = (x[0].shape().rows(), ws.dims()[1], ws.dims()[0]);
        let gx = needs[0].then(|| {
            let mut gx = vec![0.0; rows * d_in];
            gemm(
                &mut gx,
                g.data(),
                Trans::No,
                x[1].data(),
                Trans::No,
                rows,
                d_out,
                d_in,
                false,
                par_for(2 * rows * d_in * d_out),
            );
            GradPart::Dense(Tensor::from_vec(gx, x[0].shape()))
        });
        let gw = needs[1].then(|| GradPart::Outer {
            a: g.clone(),
            b: x[0].clone(),
        });
        let mut out = vec![gx, gw];
        if x.len() > 2 {
            out.push(needs[2].then(|| {
                GradPart::Dense(Tensor::from_vec(sum_rows(g.data(), d_out), x[2].shape()))
            }));
        }
        out
    }
}

impl<'t> Var<'t> {
    /// `self·Wᵀ + b` for `W [out, in]`, `b [out]`.
    ///
    /// # Panics
    /// If the last axis of `self` differs from `in`, or the bias length from `out`.
    #[track_caller]
    pub fn linear(self, weight: Var<'t>, bias: Option<Var<'t>>) -> Var<'t> {
        let op = LinearOp {
            weight_t: (SMALL_BATCH.contains(&self.shape().rows()) && weight.shape().rank() == 2)
                .then(|| self.tape().transposed(weight)),
        };
        match bias {
            Some(b) => self.apply(op, &[weight, b]),
            None => self.apply(op, &[weight]),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_with_and_without_bias() {
        let x = rand_tensor(&[5, 3], -1.0, 1.0, 1);
        let w = rand_tensor(&[4, 3], -1.0, 1.0, 2);
        let b = rand_tensor(&[4], -1.0, 1.0, 3);
        assert_grads(&[x.clone(), w.clone(), b], |v| {
            v[0].linear(v[1], Some(v[2]))
        });
        assert_grads(&[rand_tensor(&[2, 3, 3], -1.0, 1.0, 4), w.clone()], |v| {
            v[0].linear(v[1], None)
        });
        // One row (the dot-product kernel) and more rows than `SMALL_BATCH` (no transposed
        // weight) take the other two forward paths.
        for (rows, seed) in [(1, 5), (70, 6)] {
            assert_grads(
                &[rand_tensor(&[rows, 3], -1.0, 1.0, seed), w.clone()],
                |v| v[0].linear(v[1], None),
            );
        }
    }
}
