//! DreamerV3's return normalisation: the λ-returns that drive the actor are divided by
//! `S = max(L, hi − lo)`, with `lo` and `hi` EMAs of each batch's 5th and 95th percentiles,
//!
//! `lo ← d·lo + (1 − d)·P₅(R^λ)`, `hi ← d·hi + (1 − d)·P₉₅(R^λ)` (both start at 0),
//!
//! updated with the batch before it is scaled (as the 2023 release's `Moments`). `L = 1` keeps
//! returns of small spread unscaled rather than magnifying their noise.
//!
//! The two EMAs are entries of the parameter store, `return_norm/lo` and `return_norm/hi`
//! (outside every optimiser), so that a checkpoint holds them and a resumed run scales as the
//! uninterrupted one would.

use nn::stats::quantile;
use nn::{ParamId, ParamStore, Tensor};

/// The lower and upper percentiles (DreamerV3's `perclo`, `perchi`).
const PERCENTILES: (f32, f32) = (0.05, 0.95);

/// The EMA state and its settings.
#[derive(Clone, Debug)]
pub struct ReturnNormalizer {
    /// The EMA decay `d`.
    pub decay: f32,
    /// The smallest divisor `L`.
    pub limit: f32,
    lo: ParamId,
    hi: ParamId,
}

/// One batch's step of the normaliser: the EMAs it leads to and the divisor they give.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReturnScale {
    /// The updated `lo`.
    pub lo: f32,
    /// The updated `hi`.
    pub hi: f32,
    /// `S = max(L, hi − lo)`.
    pub scale: f32,
}

impl ReturnNormalizer {
    /// Registers `return_norm/lo` and `return_norm/hi` at 0.
    pub fn new(decay: f32, limit: f32, store: &mut ParamStore) -> Self {
        ReturnNormalizer {
            decay,
            limit,
            lo: store.add("return_norm/lo", Tensor::zeros([1])),
            hi: store.add("return_norm/hi", Tensor::zeros([1])),
        }
    }

    /// The step for a batch of λ-returns (read from `store`, not written: the caller commits
    /// it with [`ReturnNormalizer::commit`] once the update succeeded). `None` when `returns` is
    /// empty or holds a NaN.
    pub fn step(&self, store: &ParamStore, returns: &[f32]) -> Option<ReturnScale> {
        let p_lo = quantile(returns, PERCENTILES.0)?;
        let p_hi = quantile(returns, PERCENTILES.1)?;
        let d = self.decay;
        let lo = d * store.get(self.lo).data()[0] + (1.0 - d) * p_lo;
        let hi = d * store.get(self.hi).data()[0] + (1.0 - d) * p_hi;
        Some(ReturnScale {
            lo,
            hi,
            scale: (hi - lo).max(self.limit),
        })
    }

    /// Stores the EMAs of `step`.
    pub fn commit(&self, store: &mut ParamStore, step: ReturnScale) {
        store.set(self.lo, Tensor::from_vec(vec![step.lo], [1]));
        store.set(self.hi, Tensor::from_vec(vec![step.hi], [1]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emas_follow_the_percentiles_and_small_spreads_stay_unscaled() {
        let mut store = ParamStore::new();
        let norm = ReturnNormalizer::new(0.99, 1.0, &mut store);
        // 0, 1, …, 100: P5 = 5, P95 = 95.
        let wide: Vec<f32> = (0..=100).map(|v| v as f32).collect();
        let s = norm.step(&store, &wide).unwrap();
        assert!(
            (s.lo - 0.05).abs() < 1e-5 && (s.hi - 0.95).abs() < 1e-5,
            "{s:?}"
        );
        assert_eq!(s.scale, 1.0, "a spread of 0.9 is not scaled up");
        assert_eq!(store.get(norm.hi).data()[0], 0.0, "step does not write");
        norm.commit(&mut store, s);
        for _ in 0..2000 {
            let s = norm.step(&store, &wide).unwrap();
            norm.commit(&mut store, s);
        }
        let s = norm.step(&store, &wide).unwrap();
        assert!((s.scale - 90.0).abs() < 0.1, "converges to P95 − P5: {s:?}");
        assert_eq!(norm.step(&store, &[1.0, f32::NAN]), None);
        assert_eq!(norm.step(&store, &[]), None);
    }
}
