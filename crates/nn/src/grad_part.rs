//! Gradient contributions in the form an op can produce them cheaply, and their accumulation.
//!
//! A weight shared by the `T` steps of a recurrent loop receives `T` contributions `Gₜᵀ·xₜ`, each
//! a product with an inner dimension of only the batch size (16 in the paper's RSSM). Computed one
//! by one, every contribution reads and writes the whole weight-sized gradient for a few FLOPs per
//! element. Returned as [`GradPart::Outer`] they are kept until the weight's node is reached in the
//! reverse sweep (all its contributions are in by then) and summed by one GEMM over the stacked
//! rows: `Σₜ Gₜᵀ·xₜ = [G₁; …; G_T]ᵀ·[x₁; …; x_T]`. Likewise a row slice's gradient
//! ([`GradPart::Rows`]) is added into its rows instead of being spread over a zero-filled
//! full-size tensor per step.

use std::sync::{Arc, OnceLock};

use crate::kernels::gemm::{gemm, Trans};
use crate::threads::par_for;
use crate::{Shape, Tensor};

/// One input's gradient, as returned by [`crate::Op::backward_parts`].
#[derive(Clone, Debug)]
pub enum GradPart {
    /// The whole gradient, with the input's number of elements.
    Dense(Tensor),
    /// The gradient of rows `start..start + n` of the input's first axis, where `grad` holds `n`
    /// such rows; zero elsewhere.
    Rows {
        /// First row.
        start: usize,
        /// The rows' gradient.
        grad: Tensor,
    },
    /// `aᵀ·b` for `a: [n, p]` and `b: [n, q]` (both viewed as matrices with the last axis as
    /// columns), for an input of `p·q` elements such as a `[p, q]` weight.
    Outer {
        /// The left factor, e.g. the output gradient `G`.
        a: Tensor,
        /// The right factor, e.g. the layer's input `x`.
        b: Tensor,
    },
}

impl GradPart {
    /// The tensors whose values make up this part (for the NaN check).
    pub(crate) fn tensors(&self) -> Vec<&Tensor> {
        match self {
            GradPart::Dense(t) | GradPart::Rows { grad: t, .. } => vec![t],
            GradPart::Outer { a, b } => vec![a, b],
        }
    }

    /// The dense gradients for `inputs` from one gradient part per input: how an op that
    /// implements [`crate::Op::backward_parts`] implements [`crate::Op::backward`].
    ///
    /// # Panics
    /// If a part does not fit its input.
    #[track_caller]
    pub fn into_dense_all(parts: Vec<Option<GradPart>>, inputs: &[&Tensor]) -> Vec<Option<Tensor>> {
        parts
            .into_iter()
            .zip(inputs)
            .map(|(p, x)| p.map(|p| p.into_dense(x.shape())))
            .collect()
    }

    /// The dense gradient for an input of shape `shape`.
    ///
    /// # Panics
    /// If the part does not fit `shape`.
    #[track_caller]
    pub fn into_dense(self, shape: Shape) -> Tensor {
        let mut acc = GradAcc::default();
        acc.add(self, "into_dense", 0, shape, None);
        acc.finish(shape, None)
    }
}

/// Outer-product parts are summed in groups of this many as they arrive (eight steps of a
/// recurrent loop), each group on another thread when there is one.
const GROUP: usize = 8;

/// The sum of the gradient parts one node has received so far.
#[derive(Default)]
pub(crate) struct GradAcc {
    dense: Option<Tensor>,
    outer: Vec<(Tensor, Tensor)>,
    // Sums of earlier groups of `GROUP` outer parts, in arrival order.
    groups: Vec<Arc<OnceLock<Vec<f32>>>>,
}

impl GradAcc {
    /// Adds `part` for a node of shape `shape`; `op` and `input` name the producer in panics.
    ///
    /// Every [`GROUP`] outer parts are summed as one product right away: handed to `spawner`
    /// (a rayon scope the backward sweep runs in) when given, so that a recurrent weight's
    /// gradient is mostly done by the time the sweep reaches it, else on this thread. The groups
    /// depend only on the order of arrival, so the total does not depend on the thread count.
    #[track_caller]
    pub(crate) fn add(
        &mut self,
        part: GradPart,
        op: &str,
        input: usize,
        shape: Shape,
        spawner: Option<&rayon::Scope<'_>>,
    ) {
        match part {
            GradPart::Dense(g) => {
                assert_eq!(
                    g.numel(),
                    shape.numel(),
                    "op `{op}`: gradient {input} has shape {:?}, input has {shape:?}",
                    g.shape()
                );
                match &mut self.dense {
                    Some(acc) => acc.add_assign_scaled(&g, 1.0),
                    slot => {
                        *slot = Some(if g.shape() == shape {
                            g
                        } else {
                            g.reshape(shape)
                        })
                    }
                }
            }
            GradPart::Rows { start, grad } => {
                let row = shape.numel() / shape.dims().first().copied().unwrap_or(1).max(1);
                let (lo, n) = (start * row, grad.numel());
                assert!(
                    shape.rank() > 0 && grad.numel() % row.max(1) == 0 && lo + n <= shape.numel(),
                    "op `{op}`: gradient {input} for rows from {start} has shape {:?}, input has {shape:?}",
                    grad.shape()
                );
                let acc = self.dense.get_or_insert_with(|| Tensor::zeros(shape));
                for (a, &g) in acc.data_mut()[lo..lo + n].iter_mut().zip(grad.data()) {
                    *a += g;
                }
            }
            GradPart::Outer { a, b } => {
                let (p, q) = (a.shape().last(), b.shape().last());
                assert!(
                    a.shape().rows() == b.shape().rows() && p * q == shape.numel(),
                    "op `{op}`: gradient {input} as outer product of {:?} and {:?}, input has {shape:?}",
                    a.shape(),
                    b.shape()
                );
                self.outer.push((a, b));
                if self.outer.len() == GROUP {
                    let parts = std::mem::take(&mut self.outer);
                    let slot = Arc::new(OnceLock::new());
                    let done = Arc::clone(&slot);
                    let sum = move || {
                        crate::kernels::vzeroupper::clear_upper_state();
                        let mut out = vec![0.0; p * q];
                        outer_sum(&mut out, &parts, false, Some(faer::Par::Seq));
                        // The slot is new and set only here.
                        let _ = done.set(out);
                    };
                    match spawner {
                        Some(s) => s.spawn(move |_| sum()),
                        None => sum(),
                    }
                    self.groups.push(slot);
                }
            }
        }
    }

    /// The totals of several nodes' gradients, in the order given. With more than one thread the
    /// nodes are summed side by side, each with a single-threaded GEMM (the products of one
    /// parameter are too small to split well); each total is computed by the same code either
    /// way, so the result does not depend on the scheduling.
    pub(crate) fn finish_all<K: Send>(items: Vec<(K, GradAcc, Shape)>) -> Vec<(K, Tensor)> {
        use rayon::prelude::*;
        if crate::threads::threads() < 2 || items.len() < 2 {
            return items
                .into_iter()
                .map(|(k, acc, shape)| (k, acc.finish(shape, None)))
                .collect();
        }
        items
            .into_par_iter()
            .map(|(k, acc, shape)| {
                crate::kernels::vzeroupper::clear_upper_state();
                (k, acc.finish(shape, Some(faer::Par::Seq)))
            })
            .collect()
    }

    /// The total gradient, of shape `shape`; `par` overrides the GEMM's parallelism.
    ///
    /// # Panics
    /// If a group handed to a rayon scope is not summed yet: finish only after that scope ended.
    pub(crate) fn finish(self, shape: Shape, par: Option<faer::Par>) -> Tensor {
        let GradAcc {
            dense,
            outer,
            groups,
        } = self;
        if outer.is_empty() && groups.is_empty() {
            return dense.unwrap_or_else(|| Tensor::zeros(shape));
        }
        let has_dense = dense.is_some();
        let mut out = match dense {
            Some(d) => d.into_vec(),
            None => vec![0.0; shape.numel()],
        };
        for (k, g) in groups.iter().enumerate() {
            let sum = g.get().expect("outer-product group summed before finish");
            if k == 0 && !has_dense {
                out.copy_from_slice(sum);
            } else {
                crate::kernels::simd::widest(
                    #[inline(always)]
                    || out.iter_mut().zip(sum).for_each(|(o, &v)| *o += v),
                );
            }
        }
        if !outer.is_empty() {
            outer_sum(&mut out, &outer, has_dense || !groups.is_empty(), par);
        }
        Tensor::from_vec(out, shape)
    }
}

/// `out [p, q] (+)= Σ aᵀ·b` over `parts`, as one GEMM over the stacked rows; `par` overrides the
/// GEMM's parallelism.
fn outer_sum(
    out: &mut [f32],
    parts: &[(Tensor, Tensor)],
    accumulate: bool,
    par: Option<faer::Par>,
) {
    let (p, q) = (parts[0].0.shape().last(), parts[0].1.shape().last());
    let n: usize = parts.iter().map(|(a, _)| a.shape().rows()).sum();
    let par = par.unwrap_or_else(|| par_for(2 * n * p * q));
    let stack = |pick: fn(&(Tensor, Tensor)) -> &Tensor| -> std::borrow::Cow<'_, [f32]> {
        if parts.len() == 1 {
            return pick(&parts[0]).data().into();
        }
        let mut all = Vec::with_capacity(n * pick(&parts[0]).shape().last());
        for t in parts {
            all.extend_from_slice(pick(t).data());
        }
        all.into()
    };
    let (a, b) = (stack(|t| &t.0), stack(|t| &t.1));
    gemm(out, &a, Trans::Yes, &b, Trans::No, p, n, q, accumulate, par);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::panic_message::panic_message;

    fn t(v: &[f32], shape: &[usize]) -> Tensor {
        Tensor::from_vec(v.to_vec(), Shape::new(shape))
    }

    #[test]
    fn parts_sum_to_the_dense_gradient() {
        let shape = Shape::new(&[2, 3]);
        let mut acc = GradAcc::default();
        acc.add(GradPart::Dense(t(&[1.; 6], &[2, 3])), "t", 0, shape, None);
        acc.add(
            GradPart::Rows {
                start: 1,
                grad: t(&[1., 2., 3.], &[1, 3]),
            },
            "t",
            0,
            shape,
            None,
        );
        // aᵀ·b with a = [[1, 0], [0, 2]] (2 rows, p = 2), b = [[1, 1, 1], [1, 0, 0]] (q = 3).
        acc.add(
            GradPart::Outer {
                a: t(&[1., 0.], &[1, 2]),
                b: t(&[1., 1., 1.], &[1, 3]),
            },
            "t",
            0,
            shape,
            None,
        );
        acc.add(
            GradPart::Outer {
                a: t(&[0., 2.], &[1, 2]),
                b: t(&[1., 0., 0.], &[1, 3]),
            },
            "t",
            0,
            shape,
            None,
        );
        let g = acc.finish(shape, None);
        assert_eq!(g.data(), &[2., 2., 2., 4., 3., 4.]);
        assert_eq!(g.dims(), &[2, 3]);
    }

    #[test]
    fn rows_alone_start_from_zero() {
        let g = GradPart::Rows {
            start: 2,
            grad: t(&[5., 6.], &[1, 2]),
        }
        .into_dense(Shape::new(&[3, 2]));
        assert_eq!(g.data(), &[0., 0., 0., 0., 5., 6.]);
    }

    #[test]
    fn outer_of_the_wrong_size_names_the_op() {
        let mut acc = GradAcc::default();
        let message = panic_message(|| {
            acc.add(
                GradPart::Outer {
                    a: t(&[1., 0.], &[1, 2]),
                    b: t(&[1., 1.], &[1, 2]),
                },
                "t",
                1,
                Shape::new(&[2, 3]),
                None,
            )
        });
        assert!(
            message.starts_with("op `t`: gradient 1 as outer product of"),
            "{message}"
        );
    }

    // 19 outer parts: two groups of eight summed on the side, three left for `finish`; the same
    // total with the groups on another thread or on this one, and equal to the plain sum.
    #[test]
    fn grouped_outer_parts_match_the_plain_sum_on_any_thread() {
        let shape = Shape::new(&[3, 2]);
        let parts: Vec<(Tensor, Tensor)> = (0..19)
            .map(|i| {
                let f = i as f32;
                (
                    t(&[f, 1.0, -f, 0.5, 2.0, f * 0.1], &[2, 3]),
                    t(&[1.0, f, -0.5, 0.25], &[2, 2]),
                )
            })
            .collect();
        let total = |spawner: Option<&rayon::Scope<'_>>| {
            let mut acc = GradAcc::default();
            for (a, b) in &parts {
                let part = GradPart::Outer {
                    a: a.clone(),
                    b: b.clone(),
                };
                acc.add(part, "t", 0, shape, spawner);
            }
            acc
        };
        let here = total(None).finish(shape, None);
        let mut side = None;
        rayon::in_place_scope(|s| side = Some(total(Some(s))));
        let side = side.unwrap().finish(shape, None);
        assert_eq!(here.data(), side.data());
        let mut want = [0.0f64; 6];
        for (a, b) in &parts {
            for r in 0..2 {
                for i in 0..3 {
                    for j in 0..2 {
                        want[i * 2 + j] += (a.data()[r * 3 + i] * b.data()[r * 2 + j]) as f64;
                    }
                }
            }
        }
        for (g, w) in here.data().iter().zip(want) {
            assert!(
                (*g as f64 - w).abs() < 1e-4 * w.abs().max(1.0),
                "{g} vs {w}"
            );
        }
    }
}
