//! Evaluation curves and the two numbers Table 5 reports per run: *progress at peak* and
//! *step at peak*, and their aggregation over seeds.

use serde::{Deserialize, Serialize};

/// One evaluation of a run: after `step` environment steps of training, the driver reached
/// `progress` (laps + lap fraction, averaged over the protocol's episodes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Environment steps of training before this evaluation.
    pub step: u64,
    /// Evaluation progress (laps).
    pub progress: f32,
}

/// The best point of a curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// *Step at peak*: environment steps when the best progress was first reached.
    pub step: u64,
    /// *Progress at peak*: the best evaluation progress.
    pub progress: f32,
}

/// The peak of `curve`: its largest progress, at the smallest step that reached it.
///
/// Ties go to the earliest step because the paper's *step at peak* measures sample efficiency:
/// a run that plateaus at its best value has reached it when it first got there. Points need not
/// be sorted. Non-finite progress values (a diverged evaluation) are ignored; `None` when no
/// finite point remains, including for an empty curve.
pub fn peak(curve: &[CurvePoint]) -> Option<Peak> {
    curve
        .iter()
        .filter(|p| p.progress.is_finite())
        .fold(None, |best: Option<Peak>, p| match best {
            Some(b) if b.progress > p.progress => Some(b),
            Some(b) if b.progress == p.progress && b.step <= p.step => Some(b),
            _ => Some(Peak {
                step: p.step,
                progress: p.progress,
            }),
        })
}

/// Mean, minimum and maximum of a set of values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Arithmetic mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values`; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut n = 0usize;
        let mut sum = 0.0;
        let mut min = f64::INFINITY;
        let mut max = f64::NEG_INFINITY;
        for v in values {
            n += 1;
            sum += v;
            min = min.min(v);
            max = max.max(v);
        }
        (n > 0).then(|| Self {
            mean: sum / n as f64,
            min,
            max,
        })
    }
}

/// Table 5's numbers for one method on one track, over several seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeakAggregate {
    /// Runs that had a peak.
    pub runs: usize,
    /// Runs without any finite evaluation (not counted in the statistics).
    pub missing: usize,
    /// Step at peak over the runs.
    pub step: Stats,
    /// Progress at peak over the runs.
    pub progress: Stats,
}

impl PeakAggregate {
    /// Aggregates the peaks of several seeds' curves. A seed whose curve has no peak is counted in
    /// [`PeakAggregate::missing`] instead of being averaged as zero; `None` when no seed has one.
    pub fn of(peaks: &[Option<Peak>]) -> Option<Self> {
        let found: Vec<Peak> = peaks.iter().flatten().copied().collect();
        Some(Self {
            runs: found.len(),
            missing: peaks.len() - found.len(),
            step: Stats::of(found.iter().map(|p| p.step as f64))?,
            progress: Stats::of(found.iter().map(|p| f64::from(p.progress)))?,
        })
    }

    /// The peaks of `curves` (one per seed), aggregated.
    pub fn of_curves<C: AsRef<[CurvePoint]>>(curves: &[C]) -> Option<Self> {
        let peaks: Vec<Option<Peak>> = curves.iter().map(|c| peak(c.as_ref())).collect();
        Self::of(&peaks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(points: &[(u64, f32)]) -> Vec<CurvePoint> {
        points
            .iter()
            .map(|&(step, progress)| CurvePoint { step, progress })
            .collect()
    }

    #[test]
    fn empty_curve_has_no_peak() {
        assert_eq!(peak(&[]), None);
        assert_eq!(peak(&curve(&[(10, f32::NAN)])), None);
    }

    #[test]
    fn ties_go_to_the_first_reach() {
        let c = curve(&[(0, 0.1), (1000, 0.9), (2000, 0.9), (3000, 0.5), (4000, 0.9)]);
        assert_eq!(
            peak(&c),
            Some(Peak {
                step: 1000,
                progress: 0.9
            })
        );
        // Order of the points does not matter.
        let mut rev = c.clone();
        rev.reverse();
        assert_eq!(peak(&rev), peak(&c));
    }

    #[test]
    fn late_peak_is_found() {
        let c = curve(&[(0, 0.0), (5000, 0.7), (10000, 0.2), (15000, 1.3)]);
        assert_eq!(
            peak(&c),
            Some(Peak {
                step: 15000,
                progress: 1.3
            })
        );
    }

    #[test]
    fn peak_at_step_zero_and_nan_ignored() {
        let c = curve(&[(0, 0.4), (100, f32::NAN), (200, 0.3)]);
        assert_eq!(
            peak(&c),
            Some(Peak {
                step: 0,
                progress: 0.4
            })
        );
    }

    #[test]
    fn aggregation_over_seeds() {
        let curves = vec![
            curve(&[(0, 0.0), (100, 1.0)]),
            curve(&[(0, 0.5), (100, 0.5)]),
            curve(&[]),
        ];
        let a = PeakAggregate::of_curves(&curves).unwrap();
        assert_eq!((a.runs, a.missing), (2, 1));
        assert_eq!(a.step.min, 0.0);
        assert_eq!(a.step.max, 100.0);
        assert_eq!(a.step.mean, 50.0);
        assert_eq!(a.progress.mean, 0.75);
        assert_eq!(a.progress.min, 0.5);
        assert_eq!(a.progress.max, 1.0);
        assert_eq!(PeakAggregate::of_curves::<Vec<CurvePoint>>(&[vec![]]), None);
        assert_eq!(Stats::of([]), None);
    }
}
