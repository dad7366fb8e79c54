//! Global-norm gradient clipping (PyTorch's `clip_grad_norm_`).

use crate::kernels::simd::widest;
use crate::{Grads, ParamId};

/// The L2 norm of the gradients of `ids` taken together (missing gradients count as zero).
pub fn grad_norm(grads: &Grads, ids: &[ParamId]) -> f32 {
    // Sixteen f64 partial sums in a fixed order: the loop vectorises, and the result is the
    // same on every CPU and thread count.
    const LANES: usize = 16;
    let mut acc = [0f64; LANES];
    widest(
        #[inline(always)]
        || {
            for g in ids.iter().filter_map(|&id| grads.param(id)) {
                let chunks = g.data().chunks_exact(LANES);
                let tail = chunks.remainder();
                for c in chunks {
                    for (a, &v) in acc.iter_mut().zip(c) {
                        *a += v as f64 * v as f64;
                    }
                }
                for (a, &v) in acc.iter_mut().zip(tail) {
                    *a += v as f64 * v as f64;
                }
            }
        },
    );
    acc.iter().sum::<f64>().sqrt() as f32
}

/// Scales the gradients of `ids` by `min(1, max_norm / (norm + 1e-6))` and returns the norm
/// before clipping.
pub fn clip_grad_norm(grads: &mut Grads, ids: &[ParamId], max_norm: f32) -> f32 {
    let norm = grad_norm(grads, ids);
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for &id in ids {
            if let Some(g) = grads.param_mut(id) {
                let g = g.data_mut();
                widest(
                    #[inline(always)]
                    || g.iter_mut().for_each(|v| *v *= coef),
                );
            }
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParamStore, Tape, Tensor};

    #[test]
    fn clips_to_max_norm_and_reports_original() {
        let mut store = ParamStore::new();
        let a = store.add("a", Tensor::from_vec(vec![3.0], [1]));
        let b = store.add("b", Tensor::from_vec(vec![4.0], [1]));
        let tape = Tape::new(&store);
        // d/da (a²/2 + b²/2) = a: gradients (3, 4), norm 5.
        let loss = (tape.param(a).square() + tape.param(b).square())
            .sum()
            .scale(0.5);
        let mut g = tape.backward(loss).unwrap();
        let ids = [a, b];
        assert!((clip_grad_norm(&mut g, &ids, 1.0) - 5.0).abs() < 1e-5);
        assert!((grad_norm(&g, &ids) - 1.0).abs() < 1e-5);
        assert!((clip_grad_norm(&mut g, &ids, 10.0) - 1.0).abs() < 1e-5);
        assert!((g.param(b).unwrap().data()[0] - 0.8).abs() < 1e-5);
    }
}
