//! One fused step of a GRU cell with `torch.nn.GRUCell`'s equations, as a single op (two GEMMs
//! and one elementwise pass forward, four GEMMs backward) instead of about fifteen small ones.
//!
//! With `gi = x·W_ihᵀ + b_ih`, `gh = h·W_hhᵀ + b_hh` split into r, z, n blocks:
//! `r = σ(gi_r + gh_r)`, `z = σ(gi_z + gh_z)`, `n = tanh(gi_n + r ⊙ gh_n)`,
//! `h' = (1 − z) ⊙ n + z ⊙ h`.
//!
//! Derivative, with `G = ∂L/∂h'`: `∂z = G ⊙ (h − n)`, `∂n = G ⊙ (1 − z)`,
//! `a_n = ∂n ⊙ (1 − n²)`, `a_r = a_n ⊙ gh_n ⊙ r(1 − r)`, `a_z = ∂z ⊙ z(1 − z)`;
//! `D_i = [a_r, a_z, a_n]`, `D_h = [a_r, a_z, a_n ⊙ r]`; then `∂x = D_i·W_ih`,
//! `∂h = G ⊙ z + D_h·W_hh`, `∂W_ih = D_iᵀ·x`, `∂W_hh = D_hᵀ·h` (left to the tape as outer
//! products, see [`GradPart::Outer`]), `∂b_ih = Σ D_i`, `∂b_hh = Σ D_h`.

use super::math::{sigmoid, tanh};
use crate::kernels::column_sums::sum_rows;
use crate::kernels::gemm::{gemm, Trans};
use crate::kernels::simd::widest;
use crate::threads::par_for;
use crate::{GradPart, Op, Tensor, Var};

/// Fused GRU step; inputs `x [B, I]`, `h [B, H]`, `W_ih [3H, I]`, `W_hh [3H, H]`, `b_ih [3H]`,
/// `b_hh [3H]`; output `h' [B, H]`.
#[derive(Default)]
pub struct GruCellOp {
    // r, z, n and gh_n per row, [B, 4H], kept for backward.
    saved: Vec<f32>,
    // `W_ihᵀ` and `W_hhᵀ` for small batches (see `linear::SMALL_BATCH`).
    weights_t: Option<(Tensor, Tensor)>,
}

impl Op for GruCellOp {
    fn name(&self) -> &'static str {
        "gru_cell"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (xs, hs, wi, wh) = (x[0].shape(), x[1].shape(), x[2].shape(), x[3].shape());
        let (b, hd) = (hs.dims()[0], hs.last());
        let d_in = xs.last();
        assert!(
            xs.rank() == 2
                && hs.rank() == 2
                && xs.dims()[0] == b
                && wi.dims() == [3 * hd, d_in]
                && wh.dims() == [3 * hd, hd]
                && x[4].numel() == 3 * hd
                && x[5].numel() == 3 * hd,
            "op `gru_cell`: x {xs:?}, h {hs:?}, W_ih {wi:?}, W_hh {wh:?}, b_ih {:?}, b_hh {:?}",
            x[4].shape(),
            x[5].shape()
        );
        let mut gi = vec![0.0; b * 3 * hd];
        let mut gh = vec![0.0; b * 3 * hd];
        for (ri, rh) in gi.chunks_exact_mut(3 * hd).zip(gh.chunks_exact_mut(3 * hd)) {
            ri.copy_from_slice(x[4].data());
            rh.copy_from_slice(x[5].data());
        }
        let (par_i, par_h) = (par_for(6 * b * d_in * hd), par_for(6 * b * hd * hd));
        let (xd, hdat) = (x[0].data(), x[1].data());
        // With the tape's transposed weights the products read `Wᵀ` as stored.
        let ((wi, ti), (wh, th)) = match &self.weights_t {
            Some((wi_t, wh_t)) => ((wi_t.data(), Trans::No), (wh_t.data(), Trans::No)),
            None => ((x[2].data(), Trans::Yes), (x[3].data(), Trans::Yes)),
        };
        gemm(&mut gi, xd, Trans::No, wi, ti, b, d_in, 3 * hd, true, par_i);
        gemm(&mut gh, hdat, Trans::No, wh, th, b, hd, 3 * hd, true, par_h);
        self.saved = vec![0.0; b * 4 * hd];
        let mut out = vec![0.0; b * hd];
        let h_all = x[1].data();
        widest(
            #[inline(always)]
            || {
                for (row, o) in out.chunks_exact_mut(hd).enumerate() {
                    let (gi, gh) = (&gi[row * 3 * hd..][..3 * hd], &gh[row * 3 * hd..][..3 * hd]);
                    let h = &h_all[row * hd..][..hd];
                    let s = &mut self.saved[row * 4 * hd..][..4 * hd];
                    gates_forward(gi, gh, h, s, o);
                }
            },
        );
        Tensor::from_vec(out, [b, hd])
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
    /// `∂W_ih` and `∂W_hh` are returned as outer products for the tape to sum over all steps.
    fn backward_parts(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<GradPart>> {
        let (b, hd, d_in) = (x[1].dims()[0], x[1].shape().last(), x[0].shape().last());
        let mut di = vec![0.0; b * 3 * hd];
        let mut dh_gates = vec![0.0; b * 3 * hd];
        let mut dh = vec![0.0; b * hd];
        widest(
            #[inline(always)]
            || {
                for row in 0..b {
                    let s = &self.saved[row * 4 * hd..][..4 * hd];
                    let (gr, h) = (&g.data()[row * hd..][..hd], &x[1].data()[row * hd..][..hd]);
                    gates_backward(
                        s,
                        gr,
                        h,
                        &mut di[row * 3 * hd..][..3 * hd],
                        &mut dh_gates[row * 3 * hd..][..3 * hd],
                        &mut dh[row * hd..][..hd],
                    );
                }
            },
        );
        let gx = needs[0].then(|| {
            let mut gx = vec![0.0; b * d_in];
            gemm(
                &mut gx,
                &di,
                Trans::No,
                x[2].data(),
                Trans::No,
                b,
                3 * hd,
                d_in,
                false,
                par_for(6 * b * d_in * hd),
            );
            Tensor::from_vec(gx, x[0].shape())
        });
        let gh = needs[1].then(|| {
            gemm(
                &mut dh,
                &dh_gates,
                Trans::No,
                x[3].data(),
                Trans::No,
                b,
                3 * hd,
                hd,
                true,
                par_for(6 * b * hd * hd),
            );
            Tensor::from_vec(std::mem::take(&mut dh), x[1].shape())
        });
        let (di, dh_gates) = (
            Tensor::from_vec(di, [b, 3 * hd]),
            Tensor::from_vec(dh_gates, [b, 3 * hd]),
        );
        let gwi = needs[2].then(|| GradPart::Outer {
            a: di.clone(),
            b: x[0].clone(),
        });
        let gwh = needs[3].then(|| GradPart::Outer {
            a: dh_gates.clone(),
            b: x[1].clone(),
        });
        let gbi = needs[4].then(|| Tensor::from_vec(sum_rows(di.data(), 3 * hd), x[4].shape()));
        let gbh =
            needs[5].then(|| Tensor::from_vec(sum_rows(dh_gates.data(), 3 * hd), x[5].shape()));
        let dense = |t: Option<Tensor>| t.map(GradPart::Dense);
        vec![dense(gx), dense(gh), gwi, gwh, dense(gbi), dense(gbh)]
    }
}

/// The gates of one row: `gi`, `gh` are `[r | z | n]` pre-activations, `saved` receives
/// `[r | z | n | gh_n]` and `out` the new state. Plain slice loops, so that they vectorise.
#[inline(always)]
fn gates_forward(gi: &[f32], gh: &[f32], h: &[f32], saved: &mut [f32], out: &mut [f32]) {
    let hd = h.len();
    let (gi_r, gi_z, gi_n) = (&gi[..hd], &gi[hd..2 * hd], &gi[2 * hd..3 * hd]);
    let (gh_r, gh_z, gh_n) = (&gh[..hd], &gh[hd..2 * hd], &gh[2 * hd..3 * hd]);
    let (r, rest) = saved.split_at_mut(hd);
    let (z, rest) = rest.split_at_mut(hd);
    let (n, ghn) = rest.split_at_mut(hd);
    for ((r, &a), &b) in r.iter_mut().zip(gi_r).zip(gh_r) {
        *r = sigmoid(a + b);
    }
    for ((z, &a), &b) in z.iter_mut().zip(gi_z).zip(gh_z) {
        *z = sigmoid(a + b);
    }
    for (((n, &a), &b), &r) in n.iter_mut().zip(gi_n).zip(gh_n).zip(&*r) {
        *n = tanh(a + r * b);
    }
    ghn.copy_from_slice(gh_n);
    for (((o, &n), &z), &h) in out.iter_mut().zip(&*n).zip(&*z).zip(h) {
        *o = n + z * (h - n);
    }
}

/// The gate gradients of one row (see the module docs): `di = [a_r | a_z | a_n]`,
/// `dg = [a_r | a_z | a_n ⊙ r]`, `dh = G ⊙ z`.
#[inline(always)]
fn gates_backward(
    saved: &[f32],
    g: &[f32],
    h: &[f32],
    di: &mut [f32],
    dg: &mut [f32],
    dh: &mut [f32],
) {
    let hd = h.len();
    let (r, z, n, ghn) = (
        &saved[..hd],
        &saved[hd..2 * hd],
        &saved[2 * hd..3 * hd],
        &saved[3 * hd..4 * hd],
    );
    let (di_r, rest) = di.split_at_mut(hd);
    let (di_z, di_n) = rest.split_at_mut(hd);
    let (dg_r, rest) = dg.split_at_mut(hd);
    let (dg_z, dg_n) = rest.split_at_mut(hd);
    for (((a_n, &g), &z), &n) in di_n.iter_mut().zip(g).zip(z).zip(n) {
        *a_n = g * (1.0 - z) * (1.0 - n * n);
    }
    for (((a_r, &a_n), &ghn), &r) in di_r.iter_mut().zip(&*di_n).zip(ghn).zip(r) {
        *a_r = a_n * ghn * r * (1.0 - r);
    }
    for ((((a_z, &g), &h), &n), &z) in di_z.iter_mut().zip(g).zip(h).zip(n).zip(z) {
        *a_z = g * (h - n) * z * (1.0 - z);
    }
    dg_r.copy_from_slice(di_r);
    dg_z.copy_from_slice(di_z);
    for ((d, &a_n), &r) in dg_n.iter_mut().zip(&*di_n).zip(r) {
        *d = a_n * r;
    }
    for ((d, &g), &z) in dh.iter_mut().zip(g).zip(z) {
        *d = g * z;
    }
}

/// One GRU step `h' = GRU(x, h)` with PyTorch `GRUCell` parameters, as one fused op.
///
/// # Panics
/// If the shapes do not fit `x [B, I]`, `h [B, H]`, `W_ih [3H, I]`, `W_hh [3H, H]`,
/// `b_ih [3H]`, `b_hh [3H]`.
#[track_caller]
pub fn gru_cell<'t>(
    x: Var<'t>,
    h: Var<'t>,
    w_ih: Var<'t>,
    w_hh: Var<'t>,
    b_ih: Var<'t>,
    b_hh: Var<'t>,
) -> Var<'t> {
    let tape = x.tape();
    let small = super::linear::SMALL_BATCH.contains(&x.shape().rows());
    let op = GruCellOp {
        weights_t: (small && w_ih.shape().rank() == 2 && w_hh.shape().rank() == 2)
            .then(|| (tape.transposed(w_ih), tape.transposed(w_hh))),
        ..GruCellOp::default()
    };
    tape.apply(op, &[x, h, w_ih, w_hh, b_ih, b_hh])
}

/// The same step as [`gru_cell`] composed from elementary ops (about fifteen of them, each with
/// its own pass over the data): the reference the fused op is tested against.
///
/// # Panics
/// As [`gru_cell`].
#[track_caller]
pub fn gru_cell_composed<'t>(
    x: Var<'t>,
    h: Var<'t>,
    w_ih: Var<'t>,
    w_hh: Var<'t>,
    b_ih: Var<'t>,
    b_hh: Var<'t>,
) -> Var<'t> {
    let hd = h.shape().last();
    let gi = x.linear(w_ih, Some(b_ih)).split_last(&[hd, hd, hd]);
    let gh = h.linear(w_hh, Some(b_hh)).split_last(&[hd, hd, hd]);
    let r = (gi[0] + gh[0]).sigmoid();
    let z = (gi[1] + gh[1]).sigmoid();
    let n = (gi[2] + r * gh[2]).tanh();
    // (1 − z) ⊙ n + z ⊙ h = n + z ⊙ (h − n)
    n + z * (h - n)
}

#[cfg(test)]
mod tests {
    use super::{gru_cell, gru_cell_composed};
    use crate::gradcheck::*;
    use crate::{concat, Var};

    fn composite<'t>(v: &[Var<'t>]) -> Var<'t> {
        gru_cell_composed(v[0], v[1], v[2], v[3], v[4], v[5])
    }

    fn inputs() -> Vec<crate::Tensor> {
        inputs_with_rows(3)
    }

    fn inputs_with_rows(b: usize) -> Vec<crate::Tensor> {
        let (i, h) = (4, 5);
        vec![
            rand_tensor(&[b, i], -1.0, 1.0, 1),
            rand_tensor(&[b, h], -1.0, 1.0, 2),
            rand_tensor(&[3 * h, i], -0.7, 0.7, 3),
            rand_tensor(&[3 * h, h], -0.7, 0.7, 4),
            rand_tensor(&[3 * h], -0.3, 0.3, 5),
            rand_tensor(&[3 * h], -0.3, 0.3, 6),
        ]
    }

    #[test]
    fn grad_matches_finite_differences() {
        // 3 rows use the tape's transposed weights, 1 row the weights as stored.
        for b in [3, 1] {
            assert_grads(&inputs_with_rows(b), |v| {
                gru_cell(v[0], v[1], v[2], v[3], v[4], v[5])
            });
        }
    }

    #[test]
    fn matches_composite_values_and_gradients() {
        let xs = inputs();
        let run = |fused: bool| {
            let t = crate::tape();
            let v: Vec<Var<'_>> = xs.iter().map(|x| t.leaf(x.clone())).collect();
            let y = if fused {
                gru_cell(v[0], v[1], v[2], v[3], v[4], v[5])
            } else {
                composite(&v)
            };
            // A second step makes h' feed back into the cell, as in an RSSM loop.
            let y2 = if fused {
                gru_cell(v[0], y, v[2], v[3], v[4], v[5])
            } else {
                composite(&[v[0], y, v[2], v[3], v[4], v[5]])
            };
            let out = concat(&[y, y2]);
            let val = out.value();
            let g = t.backward(out.square().sum()).unwrap();
            (
                val,
                v.iter()
                    .map(|&x| g.wrt(x).unwrap().clone())
                    .collect::<Vec<_>>(),
            )
        };
        let ((y1, g1), (y2, g2)) = (run(true), run(false));
        assert!(y1.max_abs_diff(&y2) < 1e-6);
        for (a, b) in g1.iter().zip(&g2) {
            assert!(a.max_abs_diff(b) < 1e-5);
        }
    }
}
