//! Percentile-bootstrap intervals of a mean over seeds, and of the difference of two arms' means.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{mean, percentile_interval, resampling_rng, Estimate, RESAMPLES};

/// The mean of one resample of `values`: `values.len()` draws with replacement.
fn resampled_mean(values: &[f64], rng: &mut ChaCha8Rng) -> f64 {
    let n = values.len();
    (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64
}

/// The mean of `values` (one per seed) with its 95 % percentile-bootstrap interval
/// ([`super::RESAMPLES`] resamples of the seeds with replacement). Non-finite values are left
/// out; `None` when none remains, no interval below two values.
pub fn mean_ci(values: &[f64]) -> Option<Estimate> {
    let values: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if values.is_empty() {
        return None;
    }
    let ci = (values.len() >= 2).then(|| {
        let mut rng = resampling_rng();
        percentile_interval(
            (0..RESAMPLES)
                .map(|_| resampled_mean(&values, &mut rng))
                .collect(),
        )
    });
    Some(Estimate {
        value: mean(&values),
        n: values.len(),
        ci,
    })
}

/// The difference of two arms' means, `mean(a) - mean(b)`, with its interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Difference {
    /// `mean(a) - mean(b)`.
    pub value: f64,
    /// Values in arm `a` and in arm `b`.
    pub n: (usize, usize),
    /// The 95 % percentile interval; `None` when an arm has fewer than two values.
    pub ci: Option<(f64, f64)>,
}

impl Difference {
    /// Which side of 0 the interval lies on: `Some(1)` above, `Some(-1)` below, `Some(0)` when
    /// it contains 0, `None` without an interval.
    pub fn sign(&self) -> Option<i8> {
        let (lo, hi) = self.ci?;
        Some(if lo > 0.0 {
            1
        } else if hi < 0.0 {
            -1
        } else {
            0
        })
    }
}

/// `mean(a) - mean(b)` and its 95 % percentile-bootstrap interval: each resample draws the seeds
/// of `a` and of `b` independently with replacement (the arms are separate runs), and takes the
/// difference of their means. Non-finite values are left out; `None` when an arm is empty.
pub fn difference_ci(a: &[f64], b: &[f64]) -> Option<Difference> {
    let finite = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|x| x.is_finite()).collect() };
    let (a, b) = (finite(a), finite(b));
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let ci = (a.len() >= 2 && b.len() >= 2).then(|| {
        let mut rng = resampling_rng();
        percentile_interval(
            (0..RESAMPLES)
                .map(|_| resampled_mean(&a, &mut rng) - resampled_mean(&b, &mut rng))
                .collect(),
        )
    });
    Some(Difference {
        value: mean(&a) - mean(&b),
        n: (a.len(), b.len()),
        ci,
    })
}

/// The mean over tasks (tracks, or track x input cells) of `mean(a_t) - mean(b_t)`, with its
/// 95 % percentile interval from resampling the seeds of every task and arm independently: a
/// difference of two configurations that pools several tasks without letting one task's seeds
/// stand in for another's. Non-finite values are left out and a task missing an arm is dropped;
/// `None` when no task remains. The interval needs two values or more in every remaining arm.
/// `n` is the fewest values of any arm of any task, per arm.
pub fn stratified_difference_ci(tasks: &[(Vec<f64>, Vec<f64>)]) -> Option<Difference> {
    let finite = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|x| x.is_finite()).collect() };
    let tasks: Vec<(Vec<f64>, Vec<f64>)> = tasks
        .iter()
        .map(|(a, b)| (finite(a), finite(b)))
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .collect();
    if tasks.is_empty() {
        return None;
    }
    let k = tasks.len() as f64;
    let n = (
        tasks.iter().map(|t| t.0.len()).min().unwrap_or(0),
        tasks.iter().map(|t| t.1.len()).min().unwrap_or(0),
    );
    let ci = (n.0 >= 2 && n.1 >= 2).then(|| {
        let mut rng = resampling_rng();
        percentile_interval(
            (0..RESAMPLES)
                .map(|_| {
                    tasks
                        .iter()
                        .map(|(a, b)| resampled_mean(a, &mut rng) - resampled_mean(b, &mut rng))
                        .sum::<f64>()
                        / k
                })
                .collect(),
        )
    });
    Some(Difference {
        value: tasks.iter().map(|(a, b)| mean(a) - mean(b)).sum::<f64>() / k,
        n,
        ci,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_seed_has_a_value_and_no_interval() {
        let e = mean_ci(&[0.7]).unwrap();
        assert_eq!((e.value, e.n, e.ci), (0.7, 1, None));
        assert_eq!(mean_ci(&[]), None);
        assert_eq!(mean_ci(&[f64::NAN]), None);
        // A non-finite seed is left out, not averaged.
        assert_eq!(mean_ci(&[0.7, f64::INFINITY]).unwrap().n, 1);
    }

    #[test]
    fn two_values_give_the_extremes_as_the_interval() {
        // Resampled means of {0, 1} are 0, 0.5 or 1 with probabilities 1/4, 1/2, 1/4: the 2.5 %
        // and 97.5 % quantiles of 10,000 draws are 0 and 1.
        let e = mean_ci(&[0.0, 1.0]).unwrap();
        assert_eq!(e.value, 0.5);
        assert_eq!(e.ci, Some((0.0, 1.0)));
    }

    #[test]
    fn the_interval_brackets_the_mean_and_is_reproducible() {
        let seeds = [0.8, 1.1, 1.4, 0.9, 1.3];
        let e = mean_ci(&seeds).unwrap();
        let (lo, hi) = e.ci.unwrap();
        assert!((e.value - 1.1).abs() < 1e-12);
        assert!(
            0.8 <= lo && lo < e.value && e.value < hi && hi <= 1.4,
            "{lo} {hi}"
        );
        // Narrower than the range of the seeds, but not collapsed.
        assert!(hi - lo < 0.6 && hi - lo > 0.1, "{lo} {hi}");
        assert_eq!(mean_ci(&seeds), Some(e), "same records, same interval");
        // Identical seeds: a zero-width interval at their value.
        assert_eq!(mean_ci(&[2.0; 3]).unwrap().ci, Some((2.0, 2.0)));
    }

    #[test]
    fn a_clear_difference_excludes_zero_and_an_overlap_does_not() {
        let d = difference_ci(&[10.0, 11.0, 12.0], &[0.0, 1.0, 2.0]).unwrap();
        assert_eq!(d.value, 10.0);
        assert_eq!(d.n, (3, 3));
        let (lo, hi) = d.ci.unwrap();
        assert!((8.0..=12.0).contains(&lo) && (8.0..=12.0).contains(&hi));
        assert_eq!(d.sign(), Some(1));
        let reversed = difference_ci(&[0.0, 1.0, 2.0], &[10.0, 11.0, 12.0]).unwrap();
        assert_eq!(reversed.sign(), Some(-1));
        let overlap = difference_ci(&[0.0, 2.0, 1.0], &[1.5, 0.5, 1.0]).unwrap();
        assert_eq!(overlap.sign(), Some(0));
        // An arm of one seed: the difference, but no interval and no sign.
        let thin = difference_ci(&[1.0], &[0.0, 0.1]).unwrap();
        assert_eq!((thin.ci, thin.sign(), thin.n), (None, None, (1, 2)));
        assert_eq!(difference_ci(&[], &[1.0]), None);
    }

    #[test]
    fn a_stratified_difference_averages_the_tasks_differences() {
        // Task 1: a is 1 higher; task 2: a is 3 higher. Mean difference 2.
        let tasks = vec![
            (vec![1.0, 1.1, 0.9], vec![0.0, 0.1, -0.1]),
            (vec![13.0, 13.2, 12.8], vec![10.0, 10.2, 9.8]),
        ];
        let d = stratified_difference_ci(&tasks).unwrap();
        assert!((d.value - 2.0).abs() < 1e-12, "{}", d.value);
        assert_eq!(d.n, (3, 3));
        let (lo, hi) = d.ci.unwrap();
        // Resampling within tasks keeps the 10-unit offset of task 2 out of the difference.
        assert!(1.7 < lo && hi < 2.3, "{lo} {hi}");
        assert_eq!(d.sign(), Some(1));
        // A task without one of its arms is dropped; the fewest seeds of an arm are reported.
        let partial = vec![(vec![1.0, 2.0], vec![0.0, 1.0, 2.0]), (vec![5.0], vec![])];
        let d = stratified_difference_ci(&partial).unwrap();
        assert_eq!((d.value, d.n), (0.5, (2, 3)));
        assert_eq!(stratified_difference_ci(&[(vec![], vec![1.0])]), None);
    }
}
