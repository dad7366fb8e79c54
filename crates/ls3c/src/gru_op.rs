//! The fused GRU step of [`crate::GruCell`]: both matrix products and every gate in one op.
//!
//! Forward (rows of `x [B, H]`, `s [B, D]`; blocks z, r, n of width `D`):
//! `gi = x·Wᵀ + b`, `gh = s·Uᵀ + c`, `z = σ(gi_z + gh_z)`, `r = σ(gi_r + gh_r)`,
//! `n = tanh(gi_n + r ⊙ gh_n)`, `s' = z ⊙ s + (1 − z) ⊙ n`.
//!
//! Backward, for `G = ∂L/∂s'`:
//! `∂z = G ⊙ (s − n)`, `∂n = G ⊙ (1 − z)`, `∂a_n = ∂n ⊙ (1 − n²)`, `∂r = ∂a_n ⊙ gh_n`,
//! `∂a_z = ∂z ⊙ z(1 − z)`, `∂a_r = ∂r ⊙ r(1 − r)`;
//! `∂gi = [∂a_z, ∂a_r, ∂a_n]`, `∂gh = [∂a_z, ∂a_r, ∂a_n ⊙ r]`;
//! `∂x = ∂gi·W`, `∂W = ∂giᵀ·x`, `∂b = Σ_rows ∂gi`, `∂s = G ⊙ z + ∂gh·U`, `∂U = ∂ghᵀ·s`,
//! `∂c = Σ_rows ∂gh`.

use nn::ops::math::{sigmoid, tanh};
use nn::{Op, Tensor};

use crate::mm;

/// Inputs `[x [B, H], s [B, D], W [3D, H], U [3D, D], b [3D], c [3D]]`; output `s' [B, D]`.
/// Keeps `z`, `r`, `n` and `gh_n` for the backward pass.
#[derive(Default)]
pub struct GruStep {
    z: Vec<f32>,
    r: Vec<f32>,
    n: Vec<f32>,
    ghn: Vec<f32>,
}

impl Op for GruStep {
    fn name(&self) -> &'static str {
        "gru_step"
    }

    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (xs, ss, ws, us) = (x[0].shape(), x[1].shape(), x[2].shape(), x[3].shape());
        let (rows, h, d) = (xs.rows(), xs.last(), ss.last());
        assert!(
            ss.rows() == rows
                && ws.dims() == [3 * d, h]
                && us.dims() == [3 * d, d]
                && x[4].numel() == 3 * d
                && x[5].numel() == 3 * d,
            "op `gru_step`: x {xs:?}, s {ss:?}, W {ws:?}, U {us:?}, b {:?}, c {:?}",
            x[4].shape(),
            x[5].shape()
        );
        let mut gi = mm::rows_of(x[4].data(), rows);
        mm::xwt(&mut gi, x[0].data(), x[2].data(), rows, h, 3 * d);
        let mut gh = mm::rows_of(x[5].data(), rows);
        mm::xwt(&mut gh, x[1].data(), x[3].data(), rows, d, 3 * d);
        let n_el = rows * d;
        let (mut z, mut r, mut n, mut ghn) = (
            vec![0.0; n_el],
            vec![0.0; n_el],
            vec![0.0; n_el],
            vec![0.0; n_el],
        );
        let mut out = vec![0.0; n_el];
        let sd = x[1].data();
        for b in 0..rows {
            let (gi, gh) = (&gi[b * 3 * d..][..3 * d], &gh[b * 3 * d..][..3 * d]);
            for j in 0..d {
                let k = b * d + j;
                let zk = sigmoid(gi[j] + gh[j]);
                let rk = sigmoid(gi[d + j] + gh[d + j]);
                let nk = tanh(gi[2 * d + j] + rk * gh[2 * d + j]);
                out[k] = nk + zk * (sd[k] - nk);
                (z[k], r[k], n[k], ghn[k]) = (zk, rk, nk, gh[2 * d + j]);
            }
        }
        (self.z, self.r, self.n, self.ghn) = (z, r, n, ghn);
        Tensor::from_vec(out, ss)
    }

    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let (rows, h, d) = (
            x[0].shape().rows(),
            x[0].shape().last(),
            x[1].shape().last(),
        );
        let (gd, sd) = (g.data(), x[1].data());
        let mut dgi = vec![0.0; rows * 3 * d];
        let mut dgh = vec![0.0; rows * 3 * d];
        let mut ds = vec![0.0; rows * d];
        for b in 0..rows {
            for j in 0..d {
                let k = b * d + j;
                let (z, r, n) = (self.z[k], self.r[k], self.n[k]);
                let dz = gd[k] * (sd[k] - n);
                let dan = gd[k] * (1.0 - z) * (1.0 - n * n);
                let dar = dan * self.ghn[k] * r * (1.0 - r);
                let daz = dz * z * (1.0 - z);
                let o = b * 3 * d;
                (dgi[o + j], dgi[o + d + j], dgi[o + 2 * d + j]) = (daz, dar, dan);
                (dgh[o + j], dgh[o + d + j], dgh[o + 2 * d + j]) = (daz, dar, dan * r);
                ds[k] = gd[k] * z;
            }
        }
        let gx = needs[0].then(|| {
            let mut gx = vec![0.0; rows * h];
            mm::gw(&mut gx, &dgi, x[2].data(), rows, h, 3 * d);
            Tensor::from_vec(gx, x[0].shape())
        });
        let gs = needs[1].then(|| {
            mm::gw(&mut ds, &dgh, x[3].data(), rows, d, 3 * d);
            Tensor::from_vec(ds, x[1].shape())
        });
        let gw = needs[2]
            .then(|| Tensor::from_vec(mm::gtx(&dgi, x[0].data(), rows, h, 3 * d), x[2].shape()));
        let gu =
            needs[3].then(|| Tensor::from_vec(mm::gtx(&dgh, sd, rows, d, 3 * d), x[3].shape()));
        let gb = needs[4].then(|| Tensor::from_vec(mm::col_sums(&dgi, 3 * d), x[4].shape()));
        let gc = needs[5].then(|| Tensor::from_vec(mm::col_sums(&dgh, 3 * d), x[5].shape()));
        vec![gx, gs, gw, gu, gb, gc]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::gradcheck::{assert_grads, rand_tensor};
    use nn::tape;

    fn inputs(rows: usize, h: usize, d: usize) -> Vec<Tensor> {
        vec![
            rand_tensor(&[rows, h], -1.0, 1.0, 1),
            rand_tensor(&[rows, d], -1.0, 1.0, 2),
            rand_tensor(&[3 * d, h], -0.7, 0.7, 3),
            rand_tensor(&[3 * d, d], -0.7, 0.7, 4),
            rand_tensor(&[3 * d], -0.5, 0.5, 5),
            rand_tensor(&[3 * d], -0.5, 0.5, 6),
        ]
    }

    // The composed reference of the module docs, on plain tape inputs.
    fn composed<'t>(v: &[nn::Var<'t>], d: usize) -> nn::Var<'t> {
        let gi = v[0].linear(v[2], Some(v[4])).split_last(&[d, d, d]);
        let gh = v[1].linear(v[3], Some(v[5])).split_last(&[d, d, d]);
        let z = (gi[0] + gh[0]).sigmoid();
        let r = (gi[1] + gh[1]).sigmoid();
        let n = (gi[2] + r * gh[2]).tanh();
        n + z * (v[1] - n)
    }

    #[test]
    fn fused_gradients_match_finite_differences() {
        for (rows, h, d) in [(3, 4, 5), (1, 2, 3)] {
            assert_grads(&inputs(rows, h, d), |v| {
                v[0].apply(GruStep::default(), &v[1..])
            });
        }
    }

    #[test]
    fn fused_matches_composed_values_and_gradients() {
        let (rows, h, d) = (6, 7, 5);
        let xs = inputs(rows, h, d);
        let run = |fused: bool| {
            let t = tape();
            let v: Vec<_> = xs.iter().map(|x| t.leaf(x.clone())).collect();
            let y = if fused {
                v[0].apply(GruStep::default(), &v[1..])
            } else {
                composed(&v, d)
            };
            let val = y.value();
            let loss = (y * y).sum();
            let g = t.backward(loss).unwrap();
            let grads: Vec<Tensor> = v.iter().map(|x| g.wrt(*x).unwrap().clone()).collect();
            (val, grads)
        };
        let (yf, gf) = run(true);
        let (yc, gc) = run(false);
        assert!(yf.max_abs_diff(&yc) < 1e-5);
        for (i, (a, b)) in gf.iter().zip(&gc).enumerate() {
            assert!(a.max_abs_diff(b) < 1e-4, "input {i}: {}", a.max_abs_diff(b));
        }
    }
}
