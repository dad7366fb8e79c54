//! Statistics over seeds for the ablation report and Table 5: percentile-bootstrap confidence
//! intervals of a mean ([`bootstrap`]) and the interquartile mean with its stratified bootstrap
//! ([`iqm`]).
//!
//! Every interval is a 95 % percentile interval from [`RESAMPLES`] resamples drawn by a
//! [`ChaCha8Rng`] seeded with [`BOOTSTRAP_SEED`], so the same records always give the same
//! report. An interval needs at least two values to resample: with one seed there is none, and
//! an [`Estimate`] prints its value with `n=1` instead of a made-up range.

pub mod bootstrap;
pub mod iqm;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use bootstrap::{difference_ci, mean_ci, stratified_difference_ci, Difference};
pub use iqm::{iqm, stratified_iqm_ci, trim_mean};

/// Resamples per bootstrap interval.
pub const RESAMPLES: usize = 10_000;
/// Coverage of every interval.
pub const CONFIDENCE: f64 = 0.95;
/// Seed of the resampling generator: a fixed seed makes the intervals reproducible.
pub const BOOTSTRAP_SEED: u64 = 0x5EED_B007;

/// The generator every interval draws from, fresh per interval so that one interval does not
/// depend on which others were computed before it.
pub fn resampling_rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED)
}

/// A statistic over `n` runs and, when there were enough to resample, its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The statistic of the runs themselves.
    pub value: f64,
    /// How many runs it is over.
    pub n: usize,
    /// The percentile interval `(lo, hi)`; `None` below two runs.
    pub ci: Option<(f64, f64)>,
}

impl Estimate {
    /// `0.512 [0.401, 0.633] (n=3)`, or `0.512 (n=1)` without an interval; `scale` multiplies
    /// every number first (e.g. 100 for percentages) and `digits` are the decimals.
    pub fn display(&self, digits: usize, scale: f64) -> String {
        let v = self.value * scale;
        match self.ci {
            Some((lo, hi)) => format!(
                "{v:.digits$} [{:.digits$}, {:.digits$}] (n={})",
                lo * scale,
                hi * scale,
                self.n
            ),
            None => format!("{v:.digits$} (n={})", self.n),
        }
    }

    /// Half the interval's width, when there is an interval.
    pub fn half_width(&self) -> Option<f64> {
        self.ci.map(|(lo, hi)| 0.5 * (hi - lo))
    }
}

/// The `q`-quantile (`q` in `[0, 1]`) of ascending `sorted`, interpolated linearly between the
/// order statistics at rank `q (n - 1)` (numpy's default `percentile` rule, which rliable's
/// percentile intervals use); NaN for no values.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let Some(last) = sorted.len().checked_sub(1) else {
        return f64::NAN;
    };
    let rank = q.clamp(0.0, 1.0) * last as f64;
    let below = rank.floor() as usize;
    let above = (below + 1).min(last);
    let frac = rank - below as f64;
    sorted[below] + frac * (sorted[above] - sorted[below])
}

/// The [`CONFIDENCE`] percentile interval of bootstrap replicates (sorted here).
pub(crate) fn percentile_interval(mut replicates: Vec<f64>) -> (f64, f64) {
    replicates.sort_by(f64::total_cmp);
    let tail = 0.5 * (1.0 - CONFIDENCE);
    (
        quantile(&replicates, tail),
        quantile(&replicates, 1.0 - tail),
    )
}

/// Arithmetic mean; NaN for no values.
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert_eq!(quantile(&v, 0.5), 2.5);
        // Rank 0.25 * 3 = 0.75: three quarters of the way from 1 to 2.
        assert_eq!(quantile(&v, 0.25), 1.75);
        let hundred: Vec<f64> = (0..=100).map(f64::from).collect();
        assert!((quantile(&hundred, 0.025) - 2.5).abs() < 1e-12);
        assert!((quantile(&hundred, 0.975) - 97.5).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
        assert_eq!(quantile(&[7.0], 0.9), 7.0);
    }

    #[test]
    fn estimates_print_an_interval_only_when_there_is_one() {
        let one = Estimate {
            value: 0.5,
            n: 1,
            ci: None,
        };
        assert_eq!(one.display(2, 1.0), "0.50 (n=1)");
        assert_eq!(one.half_width(), None);
        let three = Estimate {
            value: 0.5,
            n: 3,
            ci: Some((0.25, 0.75)),
        };
        assert_eq!(three.display(1, 100.0), "50.0 [25.0, 75.0] (n=3)");
        assert_eq!(three.half_width(), Some(0.25));
    }
}
