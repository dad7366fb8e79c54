//! The numbers the report gives per run, and per variant over its finished seeds with 95 %
//! bootstrap intervals (`eval::stats`).

use eval::plot::steps_label;
use eval::stats::{mean_ci, Estimate};

use super::exec::State;
use super::summary::Summary;

/// Training rounds at the end of a run whose reward losses are averaged into its final reward
/// loss (one round is `train.train_steps` updates; a single round is too noisy to compare).
pub const FINAL_ROUNDS: usize = 10;
/// Evaluation progress of one lap: the first evaluation at or above it is the run's first lap.
pub const LAP: f64 = 1.0;
/// Simulator steps of 0.01 s per agent step in racing_dreamer (its action repeat 4), for the
/// steps note; this simulator's runs use their own `env.action_repeat` (3 by default).
pub const RACING_DREAMER_SIM_PER_AGENT: f64 = 4.0;

/// One run's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct RunMetrics {
    /// Mean reward loss of the last [`FINAL_ROUNDS`] rounds (all, in a shorter run).
    pub final_reward_loss: Option<f64>,
    /// Reward-loss spikes ([`super::summary::count_spikes`]).
    pub spikes: usize,
    /// Mean progress over the run's evaluations: the area under the progress curve per
    /// evaluation, which rewards learning early as well as learning well.
    pub auc_progress: Option<f64>,
    /// Best evaluation progress.
    pub peak_progress: Option<f64>,
    /// Agent steps of the first evaluation with progress >= [`LAP`]; `None` when none got there.
    pub first_lap: Option<u64>,
    /// Agent steps of the last evaluation: what a run that never got a lap is counted at where a
    /// number is needed (a bound in its favour).
    pub last_eval: Option<u64>,
    /// Crashed evaluation episodes over all evaluation episodes.
    pub crash_fraction: Option<f64>,
    /// Seconds per gradient update.
    pub update_s: Option<f64>,
}

impl RunMetrics {
    /// The numbers of the run `s`.
    pub fn of(s: &Summary) -> Self {
        let loss: Vec<f64> = s.reward_loss.iter().map(|p| p.1).collect();
        let tail = &loss[loss.len().saturating_sub(FINAL_ROUNDS)..];
        let progress: Vec<f64> = s
            .curve
            .iter()
            .map(|p| f64::from(p.progress))
            .filter(|p| p.is_finite())
            .collect();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let (crashed, episodes) = s.crashes;
        Self {
            final_reward_loss: mean(tail),
            spikes: s.spikes(),
            auc_progress: mean(&progress),
            peak_progress: progress.iter().copied().reduce(f64::max),
            first_lap: s
                .curve
                .iter()
                .filter(|p| f64::from(p.progress) >= LAP)
                .map(|p| p.step)
                .min(),
            last_eval: s.curve.iter().map(|p| p.step).max(),
            crash_fraction: (episodes > 0).then(|| crashed as f64 / episodes as f64),
            update_s: s.update_s,
        }
    }

    /// Agent steps to the first lap, a run without one counted at its last evaluation.
    pub fn first_lap_or_last_eval(&self) -> Option<f64> {
        self.first_lap.or(self.last_eval).map(|s| s as f64)
    }
}

/// Steps to the first lap over a variant's seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstLap {
    /// Seeds that reached a lap.
    pub reached: usize,
    /// Seeds with an evaluation curve.
    pub of: usize,
    /// Agent steps over the seeds that reached it.
    pub steps: Option<Estimate>,
    /// Simulator steps per agent step of these runs.
    pub sim_per_agent: f64,
}

/// A variant's numbers over its finished seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantStats {
    /// The finished seeds behind the numbers.
    pub runs: usize,
    /// Final reward loss.
    pub final_reward_loss: Option<Estimate>,
    /// Spikes per run.
    pub spikes: Option<Estimate>,
    /// Mean evaluation progress.
    pub auc_progress: Option<Estimate>,
    /// Peak evaluation progress.
    pub peak_progress: Option<Estimate>,
    /// Steps to the first lap.
    pub first_lap: FirstLap,
    /// Crashed share of the evaluation episodes.
    pub crash_fraction: Option<Estimate>,
    /// Seconds per update.
    pub update_s: Option<Estimate>,
}

/// The finished runs among `seeds`: only those enter the statistics, so that every seed of a
/// variant trained for the same budget.
pub fn finished<'a>(seeds: &[&'a Summary]) -> Vec<&'a Summary> {
    seeds
        .iter()
        .copied()
        .filter(|s| s.state == State::Done && s.error.is_none())
        .collect()
}

impl VariantStats {
    /// The statistics of the finished runs among `seeds` (one variant on one track).
    pub fn of(seeds: &[&Summary]) -> Self {
        let done = finished(seeds);
        let metrics: Vec<RunMetrics> = done.iter().map(|s| RunMetrics::of(s)).collect();
        let over = |f: &dyn Fn(&RunMetrics) -> Option<f64>| {
            mean_ci(&metrics.iter().filter_map(f).collect::<Vec<f64>>())
        };
        let with_curve = metrics.iter().filter(|m| m.last_eval.is_some()).count();
        let reached: Vec<f64> = metrics
            .iter()
            .filter_map(|m| m.first_lap.map(|s| s as f64))
            .collect();
        Self {
            runs: done.len(),
            final_reward_loss: over(&|m| m.final_reward_loss),
            spikes: over(&|m| Some(m.spikes as f64)),
            auc_progress: over(&|m| m.auc_progress),
            peak_progress: over(&|m| m.peak_progress),
            first_lap: FirstLap {
                reached: reached.len(),
                of: with_curve,
                steps: mean_ci(&reached),
                sim_per_agent: done.first().map_or(3.0, |s| s.sim_per_agent),
            },
            crash_fraction: over(&|m| m.crash_fraction),
            update_s: over(&|m| m.update_s),
        }
    }
}

/// An estimate as a table cell, `–` when there is none.
pub fn cell(e: Option<&Estimate>, digits: usize) -> String {
    e.map_or_else(|| "–".to_string(), |e| e.display(digits, 1.0))
}

/// A share as a percentage cell: `33 % [0, 67] (n=3)`.
pub fn percent_cell(e: Option<&Estimate>) -> String {
    e.map_or_else(
        || "–".to_string(),
        |e| e.display(0, 100.0).replacen(' ', " % ", 1),
    )
}

/// `21k agent steps (63k sim steps)`: agent steps with the simulator steps of 0.01 s they are.
pub fn steps_both(agent: f64, sim_per_agent: f64) -> String {
    format!(
        "{} agent steps ({} sim steps)",
        steps_label(agent.round()),
        steps_label((agent * sim_per_agent).round())
    )
}

/// The first-lap cell: `2/3 reached: 21k [18k, 24k] (n=2) agent steps (63k sim steps)`, or
/// `0/3 reached` (`not reached` for a single seed).
pub fn first_lap_cell(f: &FirstLap) -> String {
    let Some(e) = &f.steps else {
        return match f.of {
            0 => "–".to_string(),
            1 => "not reached (n=1)".to_string(),
            n => format!("0/{n} reached"),
        };
    };
    let range = e.ci.map_or(String::new(), |(lo, hi)| {
        format!(
            " [{}, {}]",
            steps_label(lo.round()),
            steps_label(hi.round())
        )
    });
    format!(
        "{}/{} reached: {}{range} (n={}) agent steps ({} sim steps)",
        f.reached,
        f.of,
        steps_label(e.value.round()),
        e.n,
        steps_label((e.value * f.sim_per_agent).round())
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ablate::grid::grid;
    use eval::CurvePoint;

    fn summary(progress: &[f32], loss: &[f64], crashes: (usize, usize)) -> Summary {
        let run = grid(1).remove(0);
        let mut s = Summary::read(&run, std::path::Path::new("/nonexistent/run"));
        s.state = State::Done;
        s.curve = progress
            .iter()
            .enumerate()
            .map(|(i, &p)| CurvePoint {
                step: 1000 * (i as u64 + 1),
                progress: p,
            })
            .collect();
        s.reward_loss = loss
            .iter()
            .enumerate()
            .map(|(i, &l)| (i as u64, l))
            .collect();
        s.crashes = crashes;
        s
    }

    #[test]
    fn run_metrics_read_the_curves_as_declared() {
        // 12 rounds: the last 10 are 2.0 except one 4.0, so the final loss is 2.2.
        let mut loss = vec![9.0, 9.0];
        loss.extend([2.0; 9]);
        loss.push(4.0);
        let s = summary(&[0.2, 0.6, 1.1, 0.9, 1.4], &loss, (3, 25));
        let m = RunMetrics::of(&s);
        assert!((m.final_reward_loss.unwrap() - 2.2).abs() < 1e-12);
        assert!((m.auc_progress.unwrap() - 0.84).abs() < 1e-6);
        assert!((m.peak_progress.unwrap() - 1.4).abs() < 1e-6);
        // The first evaluation at or above one lap, not the best one.
        assert_eq!((m.first_lap, m.last_eval), (Some(3000), Some(5000)));
        assert_eq!(m.crash_fraction, Some(0.12));
        let never = RunMetrics::of(&summary(&[0.2, 0.99], &[], (0, 0)));
        assert_eq!((never.first_lap, never.last_eval), (None, Some(2000)));
        assert_eq!(never.first_lap_or_last_eval(), Some(2000.0));
        assert_eq!(
            (never.final_reward_loss, never.crash_fraction),
            (None, None)
        );
    }

    #[test]
    fn first_laps_count_the_seeds_that_never_got_there() {
        let seeds = [
            summary(&[0.5, 1.2], &[], (0, 10)),
            summary(&[1.0, 1.2], &[], (0, 10)),
            summary(&[0.5, 0.7], &[], (5, 10)),
        ];
        let mut unfinished = summary(&[2.0], &[], (0, 5));
        unfinished.state = State::Interrupted;
        let refs: Vec<&Summary> = seeds.iter().chain([&unfinished]).collect();
        let v = VariantStats::of(&refs);
        assert_eq!(v.runs, 3, "the unfinished run is left out");
        assert_eq!((v.first_lap.reached, v.first_lap.of), (2, 3));
        let cell = first_lap_cell(&v.first_lap);
        assert!(
            cell.starts_with("2/3 reached: 1.5k [1k, 2k] (n=2) agent steps (4.5k sim steps)"),
            "{cell}"
        );
        let crash = v.crash_fraction.unwrap();
        assert!((crash.value - 1.0 / 6.0).abs() < 1e-12 && crash.n == 3);
        assert!(
            percent_cell(Some(&crash)).starts_with("17 % ["),
            "{}",
            percent_cell(Some(&crash))
        );
        let none = VariantStats::of(&refs[2..3]);
        assert_eq!(first_lap_cell(&none.first_lap), "not reached (n=1)");
        assert_eq!(cell_of_none(), "–");
        assert_eq!(steps_both(21_000.0, 3.0), "21k agent steps (63k sim steps)");
    }

    fn cell_of_none() -> String {
        cell(None, 3)
    }
}
