//! Matrix product `A·B`, batched over leading axes.
//!
//! Derivative: for `C = A·B`, `∂L/∂A = ∂L/∂C · Bᵀ` and `∂L/∂B = Aᵀ · ∂L/∂C`; when `B` is a single
//! matrix shared by the batch, its gradient is summed over the batch.

use crate::kernels::gemm::{gemm, Trans};
use crate::threads::par_for;
use crate::{Op, Shape, Tensor, Var};

/// `[.., m, k] · [.., k, n]` (same batch) or `[.., m, k] · [k, n]` (shared right matrix).
pub struct Matmul;

struct Dims {
    batch: usize,
    m: usize,
    k: usize,
    n: usize,
    shared_b: bool,
    out: Shape,
}

fn dims(a: Shape, b: Shape) -> Dims {
    let bad = || format!("op `matmul`: shapes {a:?} and {b:?}");
    assert!(a.rank() >= 2 && b.rank() >= 2, "{}", bad());
    let (m, k) = (a.dims()[a.rank() - 2], a.last());
    let (kb, n) = (b.dims()[b.rank() - 2], b.last());
    assert_eq!(k, kb, "{}", bad());
    let shared_b = b.rank() == 2;
    if !shared_b {
        assert_eq!(
            a.dims()[..a.rank() - 2],
            b.dims()[..b.rank() - 2],
            "{}",
            bad()
        );
    }
    let out = a.with_dim(a.rank() - 1, n);
    Dims {
        batch: a.numel() / (m * k).max(1),
        m,
        k,
        n,
        shared_b,
        out,
    }
}

impl Op for Matmul {
    fn name(&self) -> &'static str {
        "matmul"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let d = dims(x[0].shape(), x[1].shape());
        let mut c = vec![0.0; d.out.numel()];
        if d.shared_b {
            // One GEMM over all batch rows at once.
            let rows = d.batch * d.m;
            gemm(
                &mut c,
                x[0].data(),
                Trans::No,
                x[1].data(),
                Trans::No,
                rows,
                d.k,
                d.n,
                false,
                par_for(2 * rows * d.k * d.n),
            );
        } else {
            let par = par_for(2 * d.m * d.k * d.n);
            for i in 0..d.batch {
                let a = &x[0].data()[i * d.m * d.k..][..d.m * d.k];
                let b = &x[1].data()[i * d.k * d.n..][..d.k * d.n];
                gemm(
                    &mut c[i * d.m * d.n..][..d.m * d.n],
                    a,
                    Trans::No,
                    b,
                    Trans::No,
                    d.m,
                    d.k,
                    d.n,
                    false,
                    par,
                );
            }
        }
        Tensor::from_vec(c, d.out)
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let d = dims(x[0].shape(), x[1].shape());
        let (ad, bd, gd) = (x[0].data(), x[1].data(), g.data());
        let par = par_for(2 * d.batch * d.m * d.k * d.n);
        let ga = needs[0].then(|| {
            let mut ga = vec![0.0; ad.len()];
            if d.shared_b {
                gemm(
                    &mut ga,
                    gd,
                    Trans::No,
                    bd,
                    Trans::Yes,
                    d.batch * d.m,
                    d.n,
                    d.k,
                    false,
                    par,
                );
            } else {
                for i in 0..d.batch {
                    let (gi, bi) = (
                        &gd[i * d.m * d.n..][..d.m * d.n],
                        &bd[i * d.k * d.n..][..d.k * d.n],
                    );
                    gemm(
                        &mut ga[i * d.m * d.k..][..d.m * d.k],
                        gi,
                        Trans::No,
                        bi,
                        Trans::Yes,
                        d.m,
                        d.n,
                        d.k,
                        false,
                        par,
                    );
                }
            }
            Tensor::from_vec(ga, x[0].shape())
        });
        let gb = needs[1].then(|| {
            let mut gb = vec![0.0; bd.len()];
            if d.shared_b {
                gemm(
                    &mut gb,
                    ad,
                    Trans::Yes,
                    gd,
                    Trans::No,
                    d.k,
                    d.batch * d.m,
                    d.n,
                    false,
                    par,
                );
            } else {
                for i in 0..d.batch {
                    let (ai, gi) = (
                        &ad[i * d.m * d.k..][..d.m * d.k],
                        &gd[i * d.m * d.n..][..d.m * d.n],
                    );
                    gemm(
                        &mut gb[i * d.k * d.n..][..d.k * d.n],
                        ai,
                        Trans::Yes,
                        gi,
                        Trans::No,
                        d.k,
                        d.m,
                        d.n,
                        false,
                        par,
                    );
                }
            }
            Tensor::from_vec(gb, x[1].shape())
        });
        vec![ga, gb]
    }
}

impl<'t> Var<'t> {
    /// Matrix product over the last two axes; `other` is either batched like `self` or a single
    /// matrix shared by the whole batch.
    ///
    /// # Panics
    /// If the inner dimensions or the batch dimensions differ.
    #[track_caller]
    pub fn matmul(self, other: Var<'t>) -> Var<'t> {
        self.apply(Matmul, &[other])
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_plain_batched_and_shared() {
        assert_grads(
            &[
                rand_tensor(&[3, 4], -1.0, 1.0, 1),
                rand_tensor(&[4, 5], -1.0, 1.0, 2),
            ],
            |v| v[0].matmul(v[1]),
        );
        assert_grads(
            &[
                rand_tensor(&[2, 3, 4], -1.0, 1.0, 3),
                rand_tensor(&[2, 4, 1], -1.0, 1.0, 4),
            ],
            |v| v[0].matmul(v[1]),
        );
        assert_grads(
            &[
                rand_tensor(&[2, 3, 4], -1.0, 1.0, 5),
                rand_tensor(&[4, 3], -1.0, 1.0, 6),
            ],
            |v| v[0].matmul(v[1]),
        );
    }
}
