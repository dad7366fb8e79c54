//! Fused affine map `y = x·Wᵀ + b` with `W` stored `[out, in]` (PyTorch's layout).
//!
//! Derivative: `∂L/∂x = G·W`, `∂L/∂W = Gᵀ·x`, `∂L/∂b = Σ_rows G`, where `G = ∂L/∂y` viewed as
//! `[rows, out]`.

use crate::kernels::gemm::{gemm, Trans};
use crate::threads::par_for;
use crate::{Op, Tensor, Var};

/// `x·Wᵀ (+ b)`; inputs are `x [.., in]`, `W [out, in]` and optionally `b [out]`.
pub struct LinearOp;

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
        let (xd, wd, acc) = (x[0].data(), x[1].data(), x.len() > 2);
        gemm(
            &mut y,
            xd,
            Trans::No,
            wd,
            Trans::Yes,
            rows,
            d_in,
            d_out,
            acc,
            par_for(2 * rows * d_in * d_out),
        );
        Tensor::from_vec(y, xs.with_dim(xs.rank() - 1, d_out))
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let ws = x[1].shape();
        let (rows, d_in, d_out) = (x[0].shape().rows(), ws.dims()[1], ws.dims()[0]);
        let par = par_for(2 * rows * d_in * d_out);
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
                par,
            );
            Tensor::from_vec(gx, x[0].shape())
        });
        let gw = needs[1].then(|| {
            let mut gw = vec![0.0; d_out * d_in];
            gemm(
                &mut gw,
                g.data(),
                Trans::Yes,
                x[0].data(),
                Trans::No,
                d_out,
                rows,
                d_in,
                false,
                par,
            );
            Tensor::from_vec(gw, ws)
        });
        let mut out = vec![gx, gw];
        if x.len() > 2 {
            out.push(needs[2].then(|| {
                let mut gb = vec![0.0; d_out];
                for row in g.data().chunks_exact(d_out) {
                    for (a, b) in gb.iter_mut().zip(row) {
                        *a += b;
                    }
                }
                Tensor::from_vec(gb, x[2].shape())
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
        match bias {
            Some(b) => self.apply(LinearOp, &[weight, b]),
            None => self.apply(LinearOp, &[weight]),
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
        assert_grads(&[rand_tensor(&[2, 3, 3], -1.0, 1.0, 4), w], |v| {
            v[0].linear(v[1], None)
        });
    }
}
