//! The search: trials in rungs, median pruning, and `trials.jsonl`, behind [`TrialRunner`] so
//! that it runs without training in the tests.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context};
use eval::CurvePoint;
use serde::{Deserialize, Serialize};

use super::report::params_text;
use super::space::{sample, Params};
use super::Plan;

/// Where a trial stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Started and not finished: continued with `--resume` by the next search.
    Running,
    /// Trained every rung.
    Complete,
    /// Stopped by the median rule.
    Pruned,
    /// Its run failed.
    Failed,
}

/// One line of `trials.jsonl`: a trial's state after a change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The trial's index.
    pub trial: usize,
    /// Where it stands.
    pub status: Status,
    /// Its hyperparameters.
    pub params: Params,
    /// Per finished rung, the best evaluation progress so far.
    pub rungs: Vec<f32>,
    /// The best of `rungs`.
    pub best: Option<f32>,
    /// Agent steps trained: the last evaluation's, at the end of the last finished rung (its
    /// budget, or a little past it where an iteration overshoots).
    pub steps: u64,
    /// Why it failed: the error and the tail of its run's stderr.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Trains a trial's run one rung further.
pub trait TrialRunner {
    /// Trains `trial` with `params` up to `budget` agent steps, continuing its run when
    /// `resume` (the trial has been started before), and returns its whole evaluation curve so
    /// far, which ends with an evaluation at the end of the rung.
    fn run_rung(
        &mut self,
        trial: usize,
        params: &Params,
        budget: u64,
        resume: bool,
    ) -> anyhow::Result<Vec<CurvePoint>>;
}

/// The last record of each trial in `path` (none when it does not exist).
pub fn read_trials(path: &Path) -> anyhow::Result<BTreeMap<usize, TrialRecord>> {
    let records = eval::read_jsonl::<TrialRecord>(path)
        .with_context(|| format!("reading {}", path.display()))?
        .records;
    Ok(records.into_iter().map(|r| (r.trial, r)).collect())
}

/// A rung's value and the agent steps its run reached: the best finite progress of `curve`, the
/// run's whole evaluation curve after the rung. The run must have evaluated after `from`, the
/// steps of the previous rung, or the value would be an earlier rung's. (A run stops at the first
/// iteration at or past its budget and evaluates there, so the last point may lie a little past
/// the budget.)
pub(super) fn rung_value(curve: &[CurvePoint], from: u64) -> anyhow::Result<(f32, u64)> {
    let last = curve.iter().map(|p| p.step).max().unwrap_or(0);
    if last <= from {
        bail!("the run did not evaluate after agent step {from} (is `run.eval_every` honoured?)");
    }
    let value = curve
        .iter()
        .map(|p| p.progress)
        .filter(|p| p.is_finite())
        .reduce(f32::max)
        .context("no finite evaluation progress")?;
    Ok((value, last))
}

/// The median of `values` (not empty); the mean of the middle two for an even count.
pub(super) fn median(mut values: Vec<f32>) -> f32 {
    values.sort_by(f32::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

/// Whether `trial` with `value` at `rung` is pruned: below the median of the completed or pruned
/// trials' values at that rung, once at least `startup` of them reported it.
fn prunes(
    state: &BTreeMap<usize, TrialRecord>,
    startup: usize,
    trial: usize,
    rung: usize,
    value: f32,
) -> bool {
    let reported: Vec<f32> = state
        .values()
        .filter(|r| r.trial != trial && matches!(r.status, Status::Complete | Status::Pruned))
        .filter_map(|r| r.rungs.get(rung).copied())
        .collect();
    reported.len() >= startup && value < median(reported)
}

/// Runs (or continues) the search of `plan` with `runner`, recording every state change in
/// `<out>/trials.jsonl`; returns the last record of every trial in the file.
pub fn search(plan: &Plan, runner: &mut dyn TrialRunner) -> anyhow::Result<Vec<TrialRecord>> {
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("creating {}", plan.out.display()))?;
    let log = plan.out.join("trials.jsonl");
    let mut state = read_trials(&log)?;
    let record = |state: &mut BTreeMap<usize, TrialRecord>, r: &TrialRecord| {
        state.insert(r.trial, r.clone());
        eval::append_jsonl(&log, r).with_context(|| format!("writing {}", log.display()))
    };
    let rungs = plan.schedule.rungs;
    for trial in 0..plan.trials {
        let params = sample(plan.space, plan.seed, trial);
        let (mut rec, started) = match state.get(&trial) {
            Some(r) if r.status != Status::Running => continue,
            Some(r) if r.params != params => bail!(
                "{}: trial {trial} was sampled with other parameters than the search space and \
                 seed give now ({:?} vs {:?}); use another --out",
                log.display(),
                r.params,
                params
            ),
            Some(r) => (r.clone(), true),
            None => {
                let r = TrialRecord {
                    trial,
                    status: Status::Running,
                    params,
                    rungs: Vec::new(),
                    best: None,
                    steps: 0,
                    error: None,
                };
                record(&mut state, &r)?;
                (r, false)
            }
        };
        eprintln!(
            "trial {trial} ({} of {}): {}",
            trial + 1,
            plan.trials,
            params_text(&rec.params)
        );
        for rung in rec.rungs.len()..rungs {
            let to = plan.schedule.budget(rung);
            let resume = started || rung > 0;
            let value = runner
                .run_rung(trial, &rec.params, to, resume)
                .and_then(|curve| rung_value(&curve, rec.steps));
            match value {
                Err(e) => {
                    rec.status = Status::Failed;
                    rec.error = Some(format!("{e:#}"));
                    eprintln!("trial {trial} FAILED at rung {}: {e:#}", rung + 1);
                }
                Ok((v, steps)) => {
                    rec.rungs.push(v);
                    rec.best = rec.rungs.iter().copied().reduce(f32::max);
                    rec.steps = steps;
                    if rung + 1 == rungs {
                        rec.status = Status::Complete;
                    } else if prunes(&state, plan.startup, trial, rung, v) {
                        rec.status = Status::Pruned;
                    }
                    eprintln!(
                        "trial {trial} rung {}/{rungs} ({to} agent steps): best progress {v:.4}{}",
                        rung + 1,
                        match rec.status {
                            Status::Pruned => " -> pruned (below the median)",
                            Status::Complete => " -> complete",
                            _ => "",
                        }
                    );
                }
            }
            record(&mut state, &rec)?;
            if rec.status != Status::Running {
                break;
            }
        }
        if rec.status == Status::Running {
            // Every rung was recorded, but not the end (the schedule cannot have changed: see
            // `check_meta`), so the trial is complete.
            rec.status = Status::Complete;
            record(&mut state, &rec)?;
        }
    }
    Ok(state.into_values().collect())
}
