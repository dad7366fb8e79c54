//! Layer normalisation over the last axis with optional scale `γ` and shift `β`, and its
//! uncentred form, RMS normalisation (the normalisation of the newer DreamerV3 generation).
//!
//! Forward: `x̂ = (x − μ)·r` with `r = 1/√(σ² + ε)`, `y = γ⊙x̂ + β`. Derivative, per row of width
//! `n` with `ĝ = γ⊙G`: `∂L/∂x = r·(ĝ − mean(ĝ) − x̂·mean(ĝ⊙x̂))`, `∂L/∂γ = Σ_rows G⊙x̂`,
//! `∂L/∂β = Σ_rows G`. RMS norm takes `μ = 0` (so `σ² = mean(x²)`), which drops the `mean(ĝ)`
//! term: `∂L/∂x = r·(ĝ − x̂·mean(ĝ⊙x̂))`.

use crate::kernels::column_sums::sum_rows;
use crate::{Op, Tensor, Var};

/// Layer norm (or RMS norm); inputs `x [.., n]` and optionally `γ [n]`, then `β [n]`.
pub struct LayerNormOp {
    /// Added to the variance.
    pub eps: f32,
    /// Subtract the mean (layer norm) or not (RMS norm).
    pub centre: bool,
    xhat: Vec<f32>,
    rstd: Vec<f32>,
}

impl LayerNormOp {
    /// A layer norm op with the given ε.
    pub fn new(eps: f32) -> Self {
        LayerNormOp {
            eps,
            centre: true,
            xhat: Vec::new(),
            rstd: Vec::new(),
        }
    }

    /// An RMS norm op with the given ε.
    pub fn rms(eps: f32) -> Self {
        LayerNormOp {
            centre: false,
            ..LayerNormOp::new(eps)
        }
    }
}

impl Op for LayerNormOp {
    fn name(&self) -> &'static str {
        if self.centre {
            "layer_norm"
        } else {
            "rms_norm"
        }
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let n = x[0].shape().last();
        assert!(x.len() <= 3, "op `layer_norm`: inputs x, γ, β");
        for t in &x[1..] {
            assert_eq!(
                t.numel(),
                n,
                "op `layer_norm`: parameter {:?} for input {:?}",
                t.shape(),
                x[0].shape()
            );
        }
        self.xhat = Vec::with_capacity(x[0].numel());
        self.rstd.clear();
        for row in x[0].data().chunks_exact(n) {
            let mu = if self.centre {
                row.iter().sum::<f32>() / n as f32
            } else {
                0.0
            };
            let var = row.iter().map(|v| (v - mu) * (v - mu)).sum::<f32>() / n as f32;
            let r = 1.0 / (var + self.eps).sqrt();
            self.rstd.push(r);
            self.xhat.extend(row.iter().map(|v| (v - mu) * r));
        }
        let mut y = self.xhat.clone();
        if let Some(gamma) = x.get(1) {
            for row in y.chunks_exact_mut(n) {
                for (v, g) in row.iter_mut().zip(gamma.data()) {
                    *v *= g;
                }
            }
        }
        if let Some(beta) = x.get(2) {
            for row in y.chunks_exact_mut(n) {
                for (v, b) in row.iter_mut().zip(beta.data()) {
                    *v += b;
                }
            }
        }
        Tensor::from_vec(y, x[0].shape())
    }
    fn backward(
        &self,
        x: &[&Tensor],
        _: &Tensor,
        g: &Tensor,
        needs: &[bool],
    ) -> Vec<Option<Tensor>> {
        let n = x[0].shape().last();
        let gamma = x.get(1).map(|t| t.data());
        let mut gx = vec![0.0; x[0].numel()];
        let mut gh = vec![0.0; n];
        for (r, ((grow, xh), dst)) in g
            .data()
            .chunks_exact(n)
            .zip(self.xhat.chunks_exact(n))
            .zip(gx.chunks_exact_mut(n))
            .enumerate()
        {
            for j in 0..n {
                gh[j] = gamma.map_or(grow[j], |gm| grow[j] * gm[j]);
            }
            let m1 = if self.centre {
                gh.iter().sum::<f32>() / n as f32
            } else {
                0.0
            };
            let m2 = gh.iter().zip(xh).map(|(a, b)| a * b).sum::<f32>() / n as f32;
            let rs = self.rstd[r];
            for j in 0..n {
                dst[j] = rs * (gh[j] - m1 - xh[j] * m2);
            }
        }
        let mut out = vec![Some(Tensor::from_vec(gx, x[0].shape()))];
        if gamma.is_some() {
            out.push(needs[1].then(|| {
                let prod: Vec<f32> = g
                    .data()
                    .iter()
                    .zip(&self.xhat)
                    .map(|(a, b)| a * b)
                    .collect();
                Tensor::from_vec(sum_rows(&prod, n), x[1].shape())
            }));
        }
        if x.len() == 3 {
            out.push(needs[2].then(|| Tensor::from_vec(sum_rows(g.data(), n), x[2].shape())));
        }
        out
    }
}

impl<'t> Var<'t> {
    /// Normalises the last axis to zero mean and unit variance, then applies `γ`, `β` if given.
    ///
    /// # Panics
    /// If `γ` or `β` do not match the last axis.
    #[track_caller]
    pub fn layer_norm(self, gamma_beta: Option<(Var<'t>, Var<'t>)>, eps: f32) -> Var<'t> {
        match gamma_beta {
            Some((g, b)) => self.apply(LayerNormOp::new(eps), &[g, b]),
            None => self.apply(LayerNormOp::new(eps), &[]),
        }
    }

    /// Divides the last axis by its root mean square, then scales by `γ` if given.
    ///
    /// # Panics
    /// If `γ` does not match the last axis.
    #[track_caller]
    pub fn rms_norm(self, gamma: Option<Var<'t>>, eps: f32) -> Var<'t> {
        match gamma {
            Some(g) => self.apply(LayerNormOp::rms(eps), &[g]),
            None => self.apply(LayerNormOp::rms(eps), &[]),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;

    #[test]
    fn grad_plain_and_affine() {
        let x = rand_tensor(&[3, 7], -2.0, 2.0, 1);
        assert_grads(std::slice::from_ref(&x), |v| v[0].layer_norm(None, 1e-5));
        let (g, b) = (
            rand_tensor(&[7], 0.5, 1.5, 2),
            rand_tensor(&[7], -0.5, 0.5, 3),
        );
        assert_grads(&[x, g, b], |v| v[0].layer_norm(Some((v[1], v[2])), 1e-5));
    }

    #[test]
    fn rms_norm_grad_plain_and_scaled() {
        let x = rand_tensor(&[3, 7], -2.0, 2.0, 1);
        assert_grads(std::slice::from_ref(&x), |v| v[0].rms_norm(None, 1e-5));
        let g = rand_tensor(&[7], 0.5, 1.5, 2);
        assert_grads(&[x, g], |v| v[0].rms_norm(Some(v[1]), 1e-5));
    }

    #[test]
    fn rms_norm_rows_come_out_with_unit_rms() {
        let t = crate::tape();
        let x = t.leaf(rand_tensor(&[4, 9], -5.0, 5.0, 3));
        let y = x.rms_norm(None, 0.0).value();
        for row in y.data().chunks(9) {
            let ms = row.iter().map(|v| v * v).sum::<f32>() / 9.0;
            assert!((ms - 1.0).abs() < 1e-5, "{ms}");
        }
    }
}
