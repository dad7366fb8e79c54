//! The report's "claims" section: each claim of the paper that the sweep can test, with a verdict
//! computed from bootstrap intervals of differences between configurations.
//!
//! A comparison pits arm `a` (the configuration the paper favours) against arm `b` over strata:
//! the grid keys the two arms share (the track, and for claims across inputs also the input), so
//! that a difference is always between runs that differ only in the compared factor. The
//! difference is the mean over strata of `mean(a) - mean(b)`, its interval from resampling each
//! stratum's seeds per arm independently (`eval::stats::stratified_difference_ci`).

use eval::stats::{difference_ci, stratified_difference_ci, Difference, RESAMPLES};

use super::grid::Run;
use super::metrics::{finished, steps_both, RunMetrics};
use super::summary::Summary;

/// Fewest seeds per arm for a verdict: below it the interval is too rough to call.
pub const MIN_SEEDS: usize = 3;

/// A per-run number a claim is about, and which way the paper says is better.
struct Metric {
    name: &'static str,
    digits: usize,
    /// `true` when the paper's favoured arm should have the larger value.
    higher_is_better: bool,
    get: fn(&RunMetrics) -> Option<f64>,
    /// Whether the values are agent steps (the difference is then given in simulator steps too).
    steps: bool,
}

const AUC: Metric = Metric {
    name: "AUC progress (laps, higher is better)",
    digits: 3,
    higher_is_better: true,
    get: |m| m.auc_progress,
    steps: false,
};
const FINAL_LOSS: Metric = Metric {
    name: "final reward loss (lower is better)",
    digits: 3,
    higher_is_better: false,
    get: |m| m.final_reward_loss,
    steps: false,
};
const SPIKES: Metric = Metric {
    name: "reward-loss spikes per run (fewer is better)",
    digits: 2,
    higher_is_better: false,
    get: |m| Some(m.spikes as f64),
    steps: false,
};
const FIRST_LAP: Metric = Metric {
    name: "agent steps to the first lap, a run without one counted at its last evaluation \
           (fewer is better)",
    digits: 0,
    higher_is_better: false,
    get: RunMetrics::first_lap_or_last_eval,
    steps: true,
};
const CRASHES: Metric = Metric {
    name: "share of crashing evaluation episodes (lower is better)",
    digits: 3,
    higher_is_better: false,
    get: |m| m.crash_fraction,
    steps: false,
};
const UPDATE_S: Metric = Metric {
    name: "seconds per gradient update (lower is better)",
    digits: 4,
    higher_is_better: false,
    get: |m| m.update_s,
    steps: false,
};

/// One side of a comparison: the grid values its runs have (`None`: any).
#[derive(Clone, Copy)]
struct Arm {
    label: &'static str,
    input: Option<&'static str>,
    cell: Option<&'static str>,
    divergence: Option<&'static str>,
}

impl Arm {
    /// The arm of one full configuration, labelled `input-cell-divergence`.
    const fn config(
        label: &'static str,
        input: &'static str,
        cell: &'static str,
        divergence: &'static str,
    ) -> Self {
        Self {
            label,
            input: Some(input),
            cell: Some(cell),
            divergence: Some(divergence),
        }
    }

    /// Whether `run` belongs to the arm.
    fn contains(&self, run: &Run) -> bool {
        let fits = |want: Option<&str>, have: &str| want.is_none_or(|w| w == have);
        fits(self.input, run.input)
            && fits(self.cell, run.cell)
            && fits(self.divergence, run.divergence)
    }
}

/// One comparison of a claim: arm `a` against arm `b` in `metric`, within strata.
#[derive(Clone)]
struct Comparison {
    a: Arm,
    b: Arm,
    strata: fn(&Run) -> String,
    metric: &'static Metric,
}

/// What a verdict says, from the difference's interval and the seeds behind it.
#[derive(Debug, PartialEq, Eq)]
pub enum Verdict {
    /// No stratum has runs of both arms.
    NoRuns,
    /// Fewer than [`MIN_SEEDS`] seeds in some arm.
    NotEnoughSeeds(usize),
    /// The interval excludes 0 in the paper's direction.
    Supported,
    /// The interval excludes 0 in the other direction.
    Contradicted,
    /// The interval contains 0.
    NotSeparable(usize),
}

impl Verdict {
    /// The verdict of `d` (of `a - b`) where the paper says `a` is higher when
    /// `higher_is_better`.
    pub fn of(d: Option<&Difference>, higher_is_better: bool) -> Self {
        let Some(d) = d else { return Self::NoRuns };
        let n = d.n.0.min(d.n.1);
        if n < MIN_SEEDS {
            return Self::NotEnoughSeeds(n);
        }
        let paper = if higher_is_better { 1 } else { -1 };
        match d.sign() {
            Some(s) if s == paper => Self::Supported,
            Some(s) if s == -paper => Self::Contradicted,
            _ => Self::NotSeparable(n),
        }
    }

    fn text(&self) -> String {
        match self {
            Self::NoRuns => "no finished runs of both arms yet".into(),
            Self::NotEnoughSeeds(n) => format!("not enough seeds (n={n})"),
            Self::Supported => "supported".into(),
            Self::Contradicted => "contradicted".into(),
            Self::NotSeparable(n) => format!("not separable at {n} seeds"),
        }
    }
}

/// `+0.120 [0.031, 0.204]`, or the value alone without an interval.
fn fmt_difference(d: &Difference, digits: usize) -> String {
    let ci = d.ci.map_or(String::new(), |(lo, hi)| {
        format!(" [{lo:+.digits$}, {hi:+.digits$}]")
    });
    format!("{:+.digits$}{ci} (n={}/{})", d.value, d.n.0, d.n.1)
}

/// The per-run values of `metric` over the finished runs of `summaries` that `arm` contains and
/// whose stratum is `key`.
fn values(
    summaries: &[Summary],
    arm: &Arm,
    strata: fn(&Run) -> String,
    key: &str,
    metric: &Metric,
) -> Vec<f64> {
    let runs: Vec<&Summary> = summaries
        .iter()
        .filter(|s| arm.contains(&s.run) && strata(&s.run) == key)
        .collect();
    finished(&runs)
        .iter()
        .filter_map(|s| (metric.get)(&RunMetrics::of(s)))
        .collect()
}

/// One comparison as a sentence: the difference over strata, its verdict, and the strata's own
/// differences.
fn comparison(
    summaries: &[Summary],
    a: &Arm,
    b: &Arm,
    strata: fn(&Run) -> String,
    metric: &Metric,
) -> String {
    let mut keys: Vec<String> = Vec::new();
    for s in summaries.iter().filter(|s| a.contains(&s.run)) {
        let k = strata(&s.run);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let tasks: Vec<(String, Vec<f64>, Vec<f64>)> = keys
        .into_iter()
        .map(|k| {
            let va = values(summaries, a, strata, &k, metric);
            let vb = values(summaries, b, strata, &k, metric);
            (k, va, vb)
        })
        .filter(|(_, va, vb)| !va.is_empty() && !vb.is_empty())
        .collect();
    let pairs: Vec<(Vec<f64>, Vec<f64>)> = tasks
        .iter()
        .map(|(_, va, vb)| (va.clone(), vb.clone()))
        .collect();
    let overall = stratified_difference_ci(&pairs);
    let verdict = Verdict::of(overall.as_ref(), metric.higher_is_better);
    let Some(overall) = overall else {
        return format!(
            "{} − {} in {}: {}.",
            a.label,
            b.label,
            metric.name,
            verdict.text()
        );
    };
    let per: Vec<String> = tasks
        .iter()
        .filter_map(|(k, va, vb)| {
            Some(format!(
                "{k} {}",
                fmt_difference(&difference_ci(va, vb)?, metric.digits)
            ))
        })
        .collect();
    let sim = if metric.steps {
        let per_agent = summaries
            .iter()
            .find(|s| a.contains(&s.run))
            .map_or(3.0, |s| s.sim_per_agent);
        format!(
            " (a difference of {})",
            steps_both(overall.value, per_agent)
        )
    } else {
        String::new()
    };
    format!(
        "{} − {} in {}: {}{sim} over {} strata: **{}** (per stratum: {}).",
        a.label,
        b.label,
        metric.name,
        fmt_difference(&overall, metric.digits),
        tasks.len(),
        verdict.text(),
        per.join("; ")
    )
}

fn by_track(r: &Run) -> String {
    r.track.clone()
}

fn by_input_and_track(r: &Run) -> String {
    format!("{}/{}", r.input, r.track)
}

/// The claims section of `report.md` over all the report's runs.
pub fn section(summaries: &[Summary]) -> String {
    let mut md = format!(
        "\n## The paper's claims\n\n\
         Each claim is a comparison of arm a (the configuration the paper favours) with arm b, on \
         the finished runs, within strata that hold every other grid key fixed (the track, and \
         for claims across inputs the input too). The difference is the mean over strata of \
         mean(a) − mean(b), with its 95 % percentile-bootstrap interval ({RESAMPLES} resamples; \
         each stratum's seeds are resampled per arm independently); `n=a/b` are the fewest seeds \
         of an arm in any stratum. Verdict rule: **supported** when the interval excludes 0 in \
         the paper's direction, **contradicted** when it excludes 0 in the other direction, \
         otherwise **not separable at N seeds**; with fewer than {MIN_SEEDS} seeds in an arm, \
         **not enough seeds (n=N)**, whatever the interval.\n"
    );
    let within = |a, b, strata: fn(&Run) -> String, metrics: &[&'static Metric]| {
        metrics
            .iter()
            .map(|&metric| Comparison {
                a,
                b,
                strata,
                metric,
            })
            .collect::<Vec<_>>()
    };
    // Figure 4's and the grid's arms; `None` keys range over the figure's other factors.
    let input = |label, input| Arm {
        label,
        input: Some(input),
        cell: Some("gru"),
        divergence: Some("kl"),
    };
    let cell = |label, cell| Arm {
        label,
        input: None,
        cell: Some(cell),
        divergence: Some("kl"),
    };
    let divergence = |label, divergence| Arm {
        label,
        input: None,
        cell: Some("gru"),
        divergence: Some(divergence),
    };
    let pbc = input("polarbarchart", "polarbarchart");
    let dcd = divergence("dcd", "dcd");
    let claims = [
        (
            "(i) The polar bar chart beats lidar and lidaroccupancy (Figure 4: GRU, KL)",
            [
                within(pbc, input("lidar", "lidar"), by_track, &[&AUC]),
                within(
                    pbc,
                    input("lidaroccupancy", "lidaroccupancy"),
                    by_track,
                    &[&AUC],
                ),
            ]
            .concat(),
        ),
        (
            "(ii) LS3C beats the GRU (Figure 5: KL, every input)",
            within(
                cell("ls3c", "ls3c"),
                cell("gru", "gru"),
                by_input_and_track,
                &[&AUC],
            ),
        ),
        (
            "(iii) DCD keeps the reward loss lower and steadier than KL and Hellinger \
             (Figure 6: GRU, every input)",
            [
                within(
                    dcd,
                    divergence("kl", "kl"),
                    by_input_and_track,
                    &[&FINAL_LOSS, &SPIKES],
                ),
                within(
                    dcd,
                    divergence("hellinger", "hellinger"),
                    by_input_and_track,
                    &[&FINAL_LOSS, &SPIKES],
                ),
            ]
            .concat(),
        ),
        (
            "(iv) The proposed configuration (polarbarchart + LS3C + DCD) beats DreamerV1 with \
             lidar (GRU, KL)",
            within(
                Arm::config("polarbarchart-ls3c-dcd", "polarbarchart", "ls3c", "dcd"),
                Arm::config("lidar-gru-kl", "lidar", "gru", "kl"),
                by_track,
                &[&AUC, &FIRST_LAP, &CRASHES, &UPDATE_S],
            ),
        ),
    ];
    for (claim, comparisons) in claims {
        md += &format!("\n**{claim}.**");
        for c in &comparisons {
            md += " ";
            md += &comparison(summaries, &c.a, &c.b, c.strata, c.metric);
        }
        md += "\n";
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diff(value: f64, n: usize, ci: Option<(f64, f64)>) -> Difference {
        Difference {
            value,
            n: (n, n),
            ci,
        }
    }

    #[test]
    fn verdicts_follow_the_declared_rule() {
        let up = diff(0.3, 3, Some((0.1, 0.5)));
        let down = diff(-0.3, 3, Some((-0.5, -0.1)));
        let across = diff(0.1, 4, Some((-0.1, 0.3)));
        assert_eq!(Verdict::of(Some(&up), true), Verdict::Supported);
        assert_eq!(Verdict::of(Some(&up), false), Verdict::Contradicted);
        assert_eq!(Verdict::of(Some(&down), false), Verdict::Supported);
        assert_eq!(Verdict::of(Some(&across), true), Verdict::NotSeparable(4));
        assert_eq!(
            Verdict::of(Some(&diff(0.3, 2, Some((0.1, 0.5)))), true),
            Verdict::NotEnoughSeeds(2)
        );
        assert_eq!(
            Verdict::of(Some(&diff(0.3, 1, None)), true),
            Verdict::NotEnoughSeeds(1)
        );
        assert_eq!(Verdict::of(None, true), Verdict::NoRuns);
        assert_eq!(Verdict::NotSeparable(3).text(), "not separable at 3 seeds");
        assert_eq!(Verdict::NotEnoughSeeds(1).text(), "not enough seeds (n=1)");
    }
}
