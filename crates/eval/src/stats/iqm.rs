//! The interquartile mean over runs and tasks, and its stratified bootstrap interval, as
//! rliable defines them (Agarwal et al., "Deep Reinforcement Learning at the Edge of the
//! Statistical Precipice", NeurIPS 2021): the IQM is the mean of the middle half of all runs'
//! scores pooled over the tasks (scipy's `trim_mean(scores, 0.25)` of the flattened runs x tasks
//! scores), and the interval resamples runs with replacement within each task separately, so
//! that every resample keeps each task's share of the runs.
//!
//! Here a task is a track and a run a seed.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{mean, percentile_interval, resampling_rng, Estimate, RESAMPLES};

/// The mean of `values` without the `int(proportion · n)` smallest and as many largest (scipy's
/// `trim_mean` rule: the cut is rounded down, so 10 values at 0.25 lose 2 from each end); NaN for
/// no values, or for a proportion of 0.5 or more that leaves none.
pub fn trim_mean(values: &[f64], proportion: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = (proportion * sorted.len() as f64).floor() as usize;
    if 2 * cut >= sorted.len() {
        return f64::NAN;
    }
    mean(&sorted[cut..sorted.len() - cut])
}

/// The interquartile mean: [`trim_mean`] at 0.25.
pub fn iqm(values: &[f64]) -> f64 {
    trim_mean(values, 0.25)
}

/// One stratified resample of `tasks`: for each task, as many draws with replacement from its own
/// runs as it has runs. Tasks are never mixed: the `i`-th result holds only values of `tasks[i]`.
pub fn stratified_resample(tasks: &[Vec<f64>], rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    tasks
        .iter()
        .map(|runs| {
            (0..runs.len())
                .map(|_| runs[rng.random_range(0..runs.len())])
                .collect()
        })
        .collect()
}

/// The IQM of the runs of all `tasks` pooled, with its 95 % stratified-bootstrap percentile
/// interval ([`super::RESAMPLES`] resamples by [`stratified_resample`]). Non-finite scores and
/// tasks left without runs are dropped; `None` when no score remains. The interval needs every
/// remaining task to have two runs or more: with a single seed of a task there is nothing to
/// resample there, and `ci` is `None`. `n` is the number of runs pooled.
pub fn stratified_iqm_ci(tasks: &[Vec<f64>]) -> Option<Estimate> {
    let tasks: Vec<Vec<f64>> = tasks
        .iter()
        .map(|t| {
            t.iter()
                .copied()
                .filter(|v| v.is_finite())
                .collect::<Vec<f64>>()
        })
        .filter(|t| !t.is_empty())
        .collect();
    let pooled: Vec<f64> = tasks.concat();
    if pooled.is_empty() {
        return None;
    }
    let ci = tasks.iter().all(|t| t.len() >= 2).then(|| {
        let mut rng = resampling_rng();
        percentile_interval(
            (0..RESAMPLES)
                .map(|_| iqm(&stratified_resample(&tasks, &mut rng).concat()))
                .collect(),
        )
    });
    Some(Estimate {
        value: iqm(&pooled),
        n: pooled.len(),
        ci,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trim_mean_cuts_the_rounded_down_share_from_each_end() {
        let ten: Vec<f64> = (0..10).map(f64::from).collect();
        // int(2.5) = 2 from each end: mean of 2..=7.
        assert_eq!(iqm(&ten), 4.5);
        // Eleven values, int(2.75) = 2: mean of 2..=8 = 5; shuffled input, same answer.
        let eleven = [10.0, 3.0, 0.0, 7.0, 1.0, 9.0, 5.0, 2.0, 8.0, 4.0, 6.0];
        assert_eq!(iqm(&eleven), 5.0);
        // Three values: int(0.75) = 0, nothing is cut, an outlier stays in.
        assert_eq!(iqm(&[1.0, 2.0, 100.0]), 103.0 / 3.0);
        // Four values: one from each end.
        assert_eq!(iqm(&[1.0, 2.0, 4.0, 100.0]), 3.0);
        assert_eq!(trim_mean(&[1.0, 2.0, 3.0], 0.0), 2.0);
        assert!(iqm(&[]).is_nan());
        assert!(trim_mean(&[1.0, 2.0], 0.5).is_nan());
    }

    #[test]
    fn the_stratified_resample_never_mixes_tasks() {
        // Disjoint values per task: any mixing would show.
        let tasks = vec![
            vec![1.0, 2.0, 3.0],
            vec![10.0, 20.0],
            vec![100.0, 200.0, 300.0, 400.0],
        ];
        let mut rng = resampling_rng();
        let mut seen_both = [false; 2];
        for _ in 0..200 {
            let r = stratified_resample(&tasks, &mut rng);
            assert_eq!(r.len(), 3);
            for (resampled, original) in r.iter().zip(&tasks) {
                assert_eq!(resampled.len(), original.len());
                assert!(resampled.iter().all(|v| original.contains(v)), "{r:?}");
            }
            // Draws are with replacement: sometimes a task repeats one run.
            seen_both[usize::from(r[1][0] == r[1][1])] = true;
        }
        assert_eq!(seen_both, [true, true]);
    }

    #[test]
    fn the_pooled_iqm_and_its_interval() {
        // Three tracks x three seeds: the pooled nine scores 0..=8 have IQM int(2.25) = 2 cut
        // from each end, mean of 2..=6 = 4.
        let tasks = vec![
            vec![0.0, 4.0, 8.0],
            vec![1.0, 5.0, 6.0],
            vec![2.0, 3.0, 7.0],
        ];
        let e = stratified_iqm_ci(&tasks).unwrap();
        assert_eq!((e.value, e.n), (4.0, 9));
        let (lo, hi) = e.ci.unwrap();
        assert!(lo < 4.0 && 4.0 < hi && lo >= 0.0 && hi <= 8.0, "{lo} {hi}");
        assert_eq!(stratified_iqm_ci(&tasks), Some(e), "reproducible");
        // One task with a single seed: the IQM, but no interval.
        let thin = stratified_iqm_ci(&[vec![1.0, 2.0], vec![3.0]]).unwrap();
        assert_eq!((thin.n, thin.ci), (3, None));
        // Empty tasks and non-finite scores are dropped.
        let sparse = stratified_iqm_ci(&[vec![], vec![1.0, f64::NAN, 3.0]]).unwrap();
        assert_eq!((sparse.value, sparse.n), (2.0, 2));
        assert!(sparse.ci.is_some());
        assert_eq!(stratified_iqm_ci(&[vec![], vec![f64::NAN]]), None);
    }
}
