//! The fused LS3C step of [`crate::Ls3cCell`]: both matrix products and the gate arithmetic of
//! eqs. (1)–(3) in one op. The transition `A s` is computed before (it depends on the structure of
//! `A`, see [`crate::Transition`]) and enters as an input.
//!
//! Forward (rows of `x [B, H]`, `s [B, D]`, `As [B, D]`; blocks z, s̃ of width `D`):
//! `a = x·Wᵀ + s·Uᵀ (+ [b_z, b_s])`, `z = σ(a_z)` (eq. 1), `c = tanh(a_s)` (eq. 2),
//! `s' = z ⊙ As + (1 − z) ⊙ c` (eq. 3).
//!
//! Backward, for `G = ∂L/∂s'`:
//! `∂As = G ⊙ z`, `∂a_z = G ⊙ (As − c) ⊙ z(1 − z)`, `∂a_s = G ⊙ (1 − z) ⊙ (1 − c²)`,
//! `∂a = [∂a_z, ∂a_s]`; `∂x = ∂a·W`, `∂W = ∂aᵀ·x`, `∂s = ∂a·U`, `∂U = ∂aᵀ·s` (the last two
//! left to the tape as outer products, see [`GradPart::Outer`]),
//! `∂b_z = Σ_rows ∂a_z`, `∂b_s = Σ_rows ∂a_s`.

use nn::kernels::column_sums::sum_rows;
use nn::kernels::simd::widest;
use nn::ops::math::{sigmoid, tanh};
use nn::{GradPart, Op, Tensor};

use crate::mm::{self, Trans};

/// Inputs `[x [B, H], s [B, D], As [B, D], W [2D, H], U [2D, D]]`, then `b_z [D]` if `bias_z` and
/// `b_s [D]` if `bias_s`; output `s' [B, D]`. Keeps `z` and `c` for the backward pass.
#[derive(Default)]
pub struct Ls3cStep {
    /// Whether a gate bias `b_z` follows the five tensor inputs.
    pub bias_z: bool,
    /// Whether a candidate bias `b_s` follows (after `b_z` when both are present).
    pub bias_s: bool,
    /// `Wᵀ` and `Uᵀ` for small batches, so the products read them without repacking (see
    /// [`nn::Tape::transposed`] and [`nn::ops::linear::SMALL_BATCH`]).
    pub weights_t: Option<(Tensor, Tensor)>,
    z: Vec<f32>,
    c: Vec<f32>,
}

impl Ls3cStep {
    /// An op expecting the given biases.
    pub fn new(bias_z: bool, bias_s: bool) -> Self {
        Ls3cStep {
            bias_z,
            bias_s,
            ..Self::default()
        }
    }
}

impl Op for Ls3cStep {
    fn name(&self) -> &'static str {
        "ls3c_step"
    }

    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (xs, ss, ws, us) = (x[0].shape(), x[1].shape(), x[3].shape(), x[4].shape());
        let (rows, h, d) = (xs.rows(), xs.last(), ss.last());
        let n_bias = self.bias_z as usize + self.bias_s as usize;
        assert!(
            x.len() == 5 + n_bias
                && ss.rows() == rows
                && x[2].shape() == ss
                && ws.dims() == [2 * d, h]
                && us.dims() == [2 * d, d]
                && x[5..].iter().all(|b| b.numel() == d),
            "op `ls3c_step`: x {xs:?}, s {ss:?}, As {:?}, W {ws:?}, U {us:?}, {} biases of {:?}",
            x[2].shape(),
            x.len().saturating_sub(5),
            x[5..].iter().map(|b| b.shape()).collect::<Vec<_>>()
        );
        let mut bias = vec![0.0; 2 * d];
        let mut k = 5;
        if self.bias_z {
            bias[..d].copy_from_slice(x[k].data());
            k += 1;
        }
        if self.bias_s {
            bias[d..].copy_from_slice(x[k].data());
        }
        let mut a = mm::rows_of(&bias, rows);
        let ((w, tw), (u, tu)) = match &self.weights_t {
            Some((w_t, u_t)) => ((w_t.data(), Trans::No), (u_t.data(), Trans::No)),
            None => ((x[3].data(), Trans::Yes), (x[4].data(), Trans::Yes)),
        };
        mm::xwt(&mut a, x[0].data(), w, tw, rows, h, 2 * d);
        mm::xwt(&mut a, x[1].data(), u, tu, rows, d, 2 * d);
        let asd = x[2].data();
        let (mut z, mut c, mut out) = (
            vec![0.0; rows * d],
            vec![0.0; rows * d],
            vec![0.0; rows * d],
        );
        widest(
            #[inline(always)]
            || {
                for ((((a, z), c), out), asd) in a
                    .chunks_exact(2 * d)
                    .zip(z.chunks_exact_mut(d))
                    .zip(c.chunks_exact_mut(d))
                    .zip(out.chunks_exact_mut(d))
                    .zip(asd.chunks_exact(d))
                {
                    let (a_z, a_s) = a.split_at(d);
                    for (z, &a) in z.iter_mut().zip(a_z) {
                        *z = sigmoid(a);
                    }
                    for (c, &a) in c.iter_mut().zip(a_s) {
                        *c = tanh(a);
                    }
                    // z ⊙ As + (1 − z) ⊙ c = c + z ⊙ (As − c)
                    for (((o, &z), &c), &s) in out.iter_mut().zip(&*z).zip(&*c).zip(asd) {
                        *o = c + z * (s - c);
                    }
                }
            },
        );
        (self.z, self.c) = (z, c);
        Tensor::from_vec(out, ss)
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

    /// `∂W` and `∂U` go to the tape as outer products, summed over all steps in one GEMM each.
    fn backward_parts(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<GradPart>> {
        let (rows, h, d) = (
            x[0].shape().rows(),
            x[0].shape().last(),
            x[1].shape().last(),
        );
        let (gd, asd) = (g.data(), x[2].data());
        let mut da = vec![0.0; rows * 2 * d];
        let mut das = vec![0.0; rows * d];
        widest(
            #[inline(always)]
            || {
                for (((((da, das), g), s), z), c) in da
                    .chunks_exact_mut(2 * d)
                    .zip(das.chunks_exact_mut(d))
                    .zip(gd.chunks_exact(d))
                    .zip(asd.chunks_exact(d))
                    .zip(self.z.chunks_exact(d))
                    .zip(self.c.chunks_exact(d))
                {
                    let (da_z, da_s) = da.split_at_mut(d);
                    for ((((o, &g), &s), &z), &c) in da_z.iter_mut().zip(g).zip(s).zip(z).zip(c) {
                        *o = g * (s - c) * z * (1.0 - z);
                    }
                    for (((o, &g), &z), &c) in da_s.iter_mut().zip(g).zip(z).zip(c) {
                        *o = g * (1.0 - z) * (1.0 - c * c);
                    }
                    for ((o, &g), &z) in das.iter_mut().zip(g).zip(z) {
                        *o = g * z;
                    }
                }
            },
        );
        let gx = needs[0].then(|| {
            let mut gx = vec![0.0; rows * h];
            mm::gw(&mut gx, &da, x[3].data(), rows, h, 2 * d);
            Tensor::from_vec(gx, x[0].shape())
        });
        let gs = needs[1].then(|| {
            let mut gs = vec![0.0; rows * d];
            mm::gw(&mut gs, &da, x[4].data(), rows, d, 2 * d);
            Tensor::from_vec(gs, x[1].shape())
        });
        let gas = needs[2].then(|| Tensor::from_vec(das, x[2].shape()));
        let da_t = Tensor::from_vec(da, [rows, 2 * d]);
        let gw = needs[3].then(|| GradPart::Outer {
            a: da_t.clone(),
            b: x[0].reshape([rows, h]),
        });
        let gu = needs[4].then(|| GradPart::Outer {
            a: da_t.clone(),
            b: x[1].reshape([rows, d]),
        });
        let dense = |t: Option<Tensor>| t.map(GradPart::Dense);
        let mut out = vec![dense(gx), dense(gs), dense(gas), gw, gu];
        if x.len() > 5 {
            let sums = sum_rows(da_t.data(), 2 * d);
            let mut k = 5;
            if self.bias_z {
                out.push(
                    needs[k].then(|| GradPart::Dense(Tensor::from_slice(&sums[..d], x[k].shape()))),
                );
                k += 1;
            }
            if self.bias_s {
                out.push(
                    needs[k].then(|| GradPart::Dense(Tensor::from_slice(&sums[d..], x[k].shape()))),
                );
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::gradcheck::{assert_grads, rand_tensor};

    fn inputs(rows: usize, h: usize, d: usize, n_bias: usize) -> Vec<Tensor> {
        let mut v = vec![
            rand_tensor(&[rows, h], -1.0, 1.0, 1),
            rand_tensor(&[rows, d], -1.0, 1.0, 2),
            rand_tensor(&[rows, d], -1.0, 1.0, 3),
            rand_tensor(&[2 * d, h], -0.7, 0.7, 4),
            rand_tensor(&[2 * d, d], -0.7, 0.7, 5),
        ];
        for k in 0..n_bias {
            v.push(rand_tensor(&[d], -0.5, 0.5, 6 + k as u64));
        }
        v
    }

    #[test]
    fn fused_gradients_match_finite_differences_for_every_bias_choice() {
        for (bz, bs) in [(true, false), (false, true), (true, true), (false, false)] {
            let n = bz as usize + bs as usize;
            assert_grads(&inputs(3, 4, 5, n), |v| {
                v[0].apply(Ls3cStep::new(bz, bs), &v[1..])
            });
        }
    }
}
