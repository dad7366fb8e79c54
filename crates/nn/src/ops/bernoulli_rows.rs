//! The Bernoulli log-likelihood of a frame, summed per row, as one op:
//! `y[r] = Σ_k (x[r,k]·l[r,k] − softplus(l[r,k]))` for logits `l [N, L]` and constant targets
//! `x [N, L]` (in `[0, 1]`; soft targets allowed).
//!
//! Derivative: `∂y[r]/∂l[r,k] = x[r,k] − σ(l[r,k])`, so `∂L/∂l[r,k] = g[r]·x[r,k] − g[r]·σ(l[r,k])`.
//!
//! The composed form (`x * l − l.softplus()` then `sum_axis(1)`) makes four `[N, L]` tensors
//! forward and five backward; a decoder's frame is the largest tensor of a world-model update
//! (the `cpu` preset: 512 × 4096). Here the forward pass writes the terms once and sums them
//! row by row ([`row_sums`]), the backward pass writes the gradient once. The values and
//! gradients are the same bits as the composed form's: the same expressions in the same order
//! (`g·x + (−g)·σ(l)` is what the tape adds up there, and `(−g)·σ = −(g·σ)` exactly).

use super::math::{sigmoid, softplus};
use crate::kernels::par_loop;
use crate::kernels::row_sums::row_sums;
use crate::{Op, Tensor, Var};

/// `Σ_k (x·l − softplus(l))` per row of `l [N, L]`, with the targets `x` held by the op.
pub struct BernoulliRowLogProb {
    /// The targets, `[N, L]` like the logits.
    pub target: Tensor,
}

impl Op for BernoulliRowLogProb {
    fn name(&self) -> &'static str {
        "bernoulli_row_log_prob"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let (l, t) = (x[0], &self.target);
        assert!(
            l.shape().rank() == 2 && l.shape() == t.shape(),
            "op `bernoulli_row_log_prob`: logits {:?} with targets {:?} (both [N, L])",
            l.shape(),
            t.shape()
        );
        let (rows, width) = (l.dims()[0], l.dims()[1]);
        let (ld, td) = (l.data(), t.data());
        let terms = par_loop::zip(
            ld,
            td,
            #[inline(always)]
            |l, x| x * l - softplus(l),
        );
        Tensor::from_vec(row_sums(&terms, rows, width), [rows])
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let (ld, td, gd) = (x[0].data(), self.target.data(), g.data());
        let width = x[0].dims()[1];
        let mut gl = vec![0.0; ld.len()];
        par_loop::fill_indexed(
            &mut gl,
            #[inline(always)]
            |start, chunk| {
                // Row by row within the chunk, so that each row's `g` is read once.
                let end = start + chunk.len();
                let mut i = start;
                while i < end {
                    let row = i / width;
                    let stop = ((row + 1) * width).min(end);
                    let gr = gd[row];
                    let out = &mut chunk[i - start..stop - start];
                    for ((o, &l), &x) in out.iter_mut().zip(&ld[i..stop]).zip(&td[i..stop]) {
                        *o = gr * x + -gr * sigmoid(l);
                    }
                    i = stop;
                }
            },
        );
        vec![Some(Tensor::from_vec(gl, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// `Σ_k (x·l − softplus(l))` for each row of the logits `self [N, L]` and targets `target
    /// [N, L]`: a Bernoulli (binary cross-entropy) log-likelihood per frame, as one op.
    ///
    /// # Shapes
    /// `self: [N, L]`, `target: [N, L]` → `[N]`.
    ///
    /// # Panics
    /// If the shapes differ or are not 2-D.
    #[track_caller]
    pub fn bernoulli_row_log_prob(self, target: &Tensor) -> Var<'t> {
        self.apply(
            BernoulliRowLogProb {
                target: target.clone(),
            },
            &[],
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::gradcheck::*;
    use crate::panic_message::panic_message;
    use crate::{tape, Tensor};

    fn targets(shape: &[usize], seed: u64, soft: bool) -> Tensor {
        let u = rand_tensor(shape, 0.0, 1.0, seed);
        if soft {
            u
        } else {
            u.map(|v| if v > 0.5 { 1.0 } else { 0.0 })
        }
    }

    #[test]
    fn grad_matches_finite_differences() {
        for (i, (shape, soft)) in [([1, 5], false), ([3, 7], true), ([4, 2], false)]
            .into_iter()
            .enumerate()
        {
            let x = targets(&shape, 10 + i as u64, soft);
            assert_grads(&[rand_tensor(&shape, -3.0, 3.0, i as u64)], |v| {
                v[0].bernoulli_row_log_prob(&x)
            });
        }
    }

    /// Values and gradients are the composed form's bit for bit, over sizes that split over
    /// threads and chunks mid-row.
    #[test]
    fn fused_is_the_composed_form_bit_for_bit() {
        for (rows, width, soft) in [(3, 5, false), (9, 100, true), (40, 4096, false)] {
            let l = rand_tensor(&[rows, width], -8.0, 8.0, 1);
            let x = targets(&[rows, width], 2, soft);
            let up = rand_tensor(&[rows], -1.0, 1.0, 3);
            let run = |fused: bool| -> (Tensor, Tensor) {
                let t = tape();
                let lv = t.leaf(l.clone());
                let y = if fused {
                    lv.bernoulli_row_log_prob(&x)
                } else {
                    (t.constant(x.clone()) * lv - lv.softplus()).sum_axis(1)
                };
                let value = y.value();
                let g = t.backward((y * t.constant(up.clone())).sum()).unwrap();
                (value, g.wrt(lv).unwrap().clone())
            };
            let (a, b) = (run(true), run(false));
            let bits = |t: &Tensor| t.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.0), bits(&b.0), "{rows}x{width}: values");
            assert_eq!(bits(&a.1), bits(&b.1), "{rows}x{width}: gradients");
        }
    }

    #[test]
    fn mismatched_targets_are_refused() {
        let t = tape();
        let l = t.leaf(Tensor::zeros([2, 3]));
        let message = panic_message(|| l.bernoulli_row_log_prob(&Tensor::zeros([2, 4])));
        assert!(
            message.starts_with("op `bernoulli_row_log_prob`: logits"),
            "{message}"
        );
        assert!(message.contains("(both [N, L])"), "{message}");
    }
}
