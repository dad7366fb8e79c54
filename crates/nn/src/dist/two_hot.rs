//! A distribution over a fixed grid of bins with two-hot targets: DreamerV3's reward and critic
//! heads, which regress a scalar as a classification over 255 bins (in symlog space, so one
//! head covers returns of any scale without tuning).
//!
//! A value `x` between bins `bₖ ≤ x < bₖ₊₁` is the two-hot vector with weight
//! `(bₖ₊₁ − x)/(bₖ₊₁ − bₖ)` on `k` and the rest on `k + 1`; values outside the grid go to its
//! end bins. `log_prob(x) = Σⱼ twohot(x)ⱼ · log_softmax(l)ⱼ`, and the mean is `Σⱼ softmax(l)ⱼ·bⱼ`.
//! The transform (DreamerV3: `symlog` on the targets, `symexp` on the mean) is the caller's, so
//! the same distribution serves either space.

use crate::{Tensor, Var};

/// `n` bins evenly spaced over `[lo, hi]` (DreamerV3: 255 over `[−20, 20]`, in symlog space).
///
/// # Panics
/// If `n < 2` or `lo >= hi`.
#[track_caller]
pub fn uniform_bins(n: usize, lo: f32, hi: f32) -> Vec<f32> {
    assert!(n >= 2 && lo < hi, "uniform_bins: need n >= 2 and lo < hi");
    (0..n)
        .map(|k| lo + (hi - lo) * k as f32 / (n - 1) as f32)
        .collect()
}

/// `n` bins at `symexp` of `n` points evenly spaced over `[−range, range]`, exactly symmetric
/// about zero (each negative bin the negation of its mirror), as [`TwoHot::mean_symmetric`]
/// needs: DreamerV3's later releases place the two-hot bins so, over about ±4.9e8 for a range
/// of 20.
///
/// # Panics
/// If `n < 2` or `range <= 0`.
#[track_caller]
pub fn symexp_bins(n: usize, range: f32) -> Vec<f32> {
    let mut bins: Vec<f32> = uniform_bins(n, -range, range)
        .into_iter()
        .map(crate::ops::symlog::symexp)
        .collect();
    for i in 0..n / 2 {
        bins[i] = -bins[n - 1 - i];
    }
    if n % 2 == 1 {
        bins[n / 2] = 0.0;
    }
    bins
}

/// The two-hot encoding of `values` over increasing `bins`: `[values.len(), bins.len()]`; a NaN
/// value gives a row of NaNs.
///
/// # Panics
/// If `bins` has fewer than two entries or is not increasing.
#[track_caller]
pub fn two_hot(values: &[f32], bins: &[f32]) -> Tensor {
    let k = bins.len();
    assert!(
        k >= 2 && bins.windows(2).all(|w| w[0] < w[1]),
        "two_hot: bins must be increasing, at least two"
    );
    let mut out = vec![0.0; values.len() * k];
    for (row, &x) in out.chunks_exact_mut(k).zip(values) {
        if x.is_nan() {
            // Propagated, so that a loss on it is NaN and the training's divergence check
            // names the term, instead of a silently wrong target.
            row.fill(f32::NAN);
            continue;
        }
        if x <= bins[0] {
            row[0] = 1.0;
            continue;
        }
        if x >= bins[k - 1] {
            row[k - 1] = 1.0;
            continue;
        }
        // The first bin above x; x lies in [bins[hi - 1], bins[hi]).
        let hi = bins.partition_point(|&b| b <= x);
        let (b0, b1) = (bins[hi - 1], bins[hi]);
        let w1 = (x - b0) / (b1 - b0);
        row[hi - 1] = 1.0 - w1;
        row[hi] = w1;
    }
    Tensor::from_vec(out, [values.len(), k])
}

/// A categorical over `bins` with logits `[rows, bins]`, read as a scalar (see the module docs).
#[derive(Clone)]
pub struct TwoHot<'t> {
    /// Logits `[rows, k]`.
    pub logits: Var<'t>,
    bins: Vec<f32>,
}

impl<'t> TwoHot<'t> {
    /// The distribution of `logits` over `bins`.
    ///
    /// # Panics
    /// If the logits' last axis is not `bins.len()`.
    #[track_caller]
    pub fn new(logits: Var<'t>, bins: &[f32]) -> Self {
        assert_eq!(
            logits.shape().last(),
            bins.len(),
            "TwoHot: logits {:?} for {} bins",
            logits.shape(),
            bins.len()
        );
        TwoHot {
            logits,
            bins: bins.to_vec(),
        }
    }

    /// `ln p(x)` of each row's value, two-hot over the bins.
    ///
    /// # Shapes
    /// `logits: [rows, k]`, `values: rows` → `[rows]`.
    pub fn log_prob(&self, values: &[f32]) -> Var<'t> {
        let target = self.logits.tape().constant(two_hot(values, &self.bins));
        (self.logits.log_softmax() * target).sum_axis(1)
    }

    /// The expected bin value per row, differentiable in the logits.
    ///
    /// # Shapes
    /// `logits: [rows, k]` → `[rows, 1]`.
    pub fn mean(&self) -> Var<'t> {
        let k = self.bins.len();
        let bins = Tensor::from_vec(self.bins.clone(), [k, 1]);
        self.logits
            .softmax()
            .matmul(self.logits.tape().constant(bins))
    }

    /// [`TwoHot::mean`] for bins symmetric about zero (`bᵢ = −b₍ₖ₋₁₋ᵢ₎`), summed as
    /// `Σⱼ (p₊ⱼ − p₋ⱼ)·b₊ⱼ` over the mirrored pairs, smallest bins first. Over bins that span
    /// many orders of magnitude (`symexp` of evenly spaced points) the plain sum loses the small
    /// terms to the large ones' rounding: a uniform distribution over ±4.9e8 sums to tens, not 0.
    /// Here equal weights on a pair cancel exactly.
    ///
    /// # Panics
    /// If the bins are not symmetric about zero.
    ///
    /// # Shapes
    /// `logits: [rows, k]` → `[rows, 1]`.
    #[track_caller]
    pub fn mean_symmetric(&self) -> Var<'t> {
        let k = self.bins.len();
        assert!(
            (0..k).all(|i| self.bins[i] == -self.bins[k - 1 - i]),
            "TwoHot::mean_symmetric: the bins are not symmetric about zero"
        );
        let half = k / 2;
        // Column c pairs the c-th positive bin from the middle with its mirror image.
        let mut pairs = vec![0.0f32; k * half];
        let mut upper = Vec::with_capacity(half);
        for c in 0..half {
            let (hi, lo) = (k - half + c, half - 1 - c);
            pairs[hi * half + c] = 1.0;
            pairs[lo * half + c] = -1.0;
            upper.push(self.bins[hi]);
        }
        let tape = self.logits.tape();
        self.logits
            .softmax()
            .matmul(tape.constant(Tensor::from_vec(pairs, [k, half])))
            .matmul(tape.constant(Tensor::from_vec(upper, [half, 1])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradcheck::*;

    #[test]
    fn the_symmetric_mean_is_the_mean_and_cancels_exactly() {
        let bins = symexp_bins(255, 20.0);
        assert!(bins.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(
            (bins[0], bins[127], bins[254]),
            (-bins[254], 0.0, bins[254])
        );
        let store = crate::ParamStore::new();
        let t = crate::Tape::new(&store);
        // Uniform logits: the pairs cancel to exactly 0; the plain sum is off by rounding.
        let uniform = TwoHot::new(t.constant(Tensor::zeros([1, 255])), &bins);
        assert_eq!(uniform.mean_symmetric().item(), 0.0);
        // Peaked logits: the same mean as an f64 sum.
        let mut logits = vec![-30.0f32; 255];
        logits[140] = 0.0;
        logits[141] = 0.5;
        let probs: Vec<f64> = {
            let e: Vec<f64> = logits.iter().map(|&l| f64::from(l).exp()).collect();
            let z: f64 = e.iter().sum();
            e.iter().map(|v| v / z).collect()
        };
        let exact: f64 = probs
            .iter()
            .zip(&bins)
            .map(|(p, b)| p * f64::from(*b))
            .sum();
        let d = TwoHot::new(t.constant(Tensor::from_vec(logits, [1, 255])), &bins);
        let got = f64::from(d.mean_symmetric().item());
        assert!(
            (got - exact).abs() < 1e-4 * exact.abs().max(1.0),
            "{got} vs {exact}"
        );
    }

    #[test]
    fn two_hot_splits_between_neighbours_and_clamps_at_the_ends() {
        let bins = uniform_bins(5, -2.0, 2.0); // -2 -1 0 1 2
        let t = two_hot(&[0.25, -1.0, 7.0, -9.0, 2.0, f32::NAN], &bins);
        let rows: Vec<&[f32]> = t.data().chunks(5).collect();
        assert_eq!(rows[0], [0.0, 0.0, 0.75, 0.25, 0.0]);
        assert_eq!(rows[1], [0.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(rows[2], [0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(rows[3], [1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(rows[4], [0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(rows[5].iter().all(|w| w.is_nan()));
        // Each encoding's weighted bin value is the value itself inside the grid.
        let v: f32 = rows[0].iter().zip(&bins).map(|(w, b)| w * b).sum();
        assert!((v - 0.25).abs() < 1e-6);
        assert_eq!(uniform_bins(255, -20.0, 20.0)[127], 0.0);
    }

    #[test]
    fn log_prob_and_mean_gradients_match_finite_differences() {
        let bins = uniform_bins(7, -3.0, 3.0);
        let values = [0.3, -2.2, 5.0];
        assert_grads(&[rand_tensor(&[3, 7], -2.0, 2.0, 4)], |v| {
            TwoHot::new(v[0], &bins).log_prob(&values)
        });
        assert_grads(&[rand_tensor(&[3, 7], -2.0, 2.0, 5)], |v| {
            TwoHot::new(v[0], &bins).mean()
        });
        let wide = symexp_bins(7, 3.0);
        assert_grads(&[rand_tensor(&[3, 7], -2.0, 2.0, 6)], |v| {
            TwoHot::new(v[0], &wide).mean_symmetric()
        });
    }

    #[test]
    fn a_confident_head_means_its_bin() {
        let t = crate::tape();
        let bins = uniform_bins(5, -2.0, 2.0);
        let mut l = vec![-30.0; 5];
        l[3] = 30.0;
        let d = TwoHot::new(t.leaf(Tensor::from_vec(l, [1, 5])), &bins);
        assert!((d.mean().value().data()[0] - 1.0).abs() < 1e-5);
        assert!(d.log_prob(&[1.0]).value().data()[0].abs() < 1e-5);
    }
}
