//! One run directory of the sweep read back for the report: its evaluation curve and crashes, its
//! reward-loss curve and spikes, its update timing.

use std::collections::BTreeMap;
use std::path::Path;

use eval::{CurvePoint, RunDir};
use serde::Deserialize;

use super::exec::{state, State};
use super::grid::Run;

/// Rounds of reward loss before a round that form its reference window; earlier rounds (the
/// window not full yet) are never spikes.
pub const SPIKE_WINDOW: usize = 10;
/// How far above the window's median a reward loss must be to be a spike.
pub const SPIKE_FACTOR: f64 = 1.5;

/// Counts the reward-loss spikes of a training curve (one value per training round).
///
/// Round `t` (for `t >= SPIKE_WINDOW`) is *above* when its loss exceeds `SPIKE_FACTOR` times the
/// median of the `SPIKE_WINDOW` rounds before it. A **spike** is a maximal run of consecutive
/// above rounds: a burst counts once, however many rounds it lasts. The paper reads such peaks
/// as the world model's reward prediction collapsing (Figure 6's discussion), so the number is a
/// count of collapses, not of rounds.
pub fn count_spikes(loss: &[f64]) -> usize {
    let mut spikes = 0;
    let mut in_spike = false;
    for t in SPIKE_WINDOW..loss.len() {
        let mut window: Vec<f64> = loss[t - SPIKE_WINDOW..t].to_vec();
        window.sort_by(f64::total_cmp);
        let median = 0.5 * (window[(SPIKE_WINDOW - 1) / 2] + window[SPIKE_WINDOW / 2]);
        let above = loss[t] > SPIKE_FACTOR * median;
        if above && !in_spike {
            spikes += 1;
        }
        in_spike = above;
    }
    spikes
}

/// The fields of a `metrics.jsonl` line the report reads; others are ignored.
#[derive(Deserialize)]
pub struct MetricsLine {
    /// Environment steps so far.
    pub step: u64,
    /// Gradient updates so far.
    #[serde(default)]
    pub train_steps: Option<u64>,
    /// Seconds since the run started.
    #[serde(default)]
    pub wall_s: Option<f64>,
    /// The round's losses.
    #[serde(default)]
    pub loss: Losses,
    /// Where the round's wall time went.
    #[serde(default)]
    pub time: Option<PhaseTimes>,
}

/// The losses of one training round, by name: `loss/reward` (or, in lines written before the
/// metric names had prefixes, `reward`; [`eval::metric`]) is the one the report reads. A value is
/// `null` when it was not finite; other values are kept as they are, unread.
#[derive(Deserialize, Default)]
#[serde(transparent)]
pub struct Losses(pub BTreeMap<String, serde_json::Value>);

impl Losses {
    /// The world model's reward loss, when the line has a finite one.
    pub fn reward(&self) -> Option<f64> {
        eval::metric(&self.0, "loss/reward")?
            .as_f64()
            .filter(|r| r.is_finite())
    }
}

/// The part of a round's time the report reads.
#[derive(Deserialize, Default)]
pub struct PhaseTimes {
    /// Seconds of the round spent in gradient updates.
    #[serde(default)]
    pub train_s: Option<f64>,
}

/// Seconds per gradient update over a run's metrics lines: the rounds' update time summed, over
/// the updates they made. A line whose update count does not exceed the previous line's (a round
/// repeated after a resume) is left out, with its time; `None` without timings.
pub fn seconds_per_update(lines: &[MetricsLine]) -> Option<f64> {
    let (mut seconds, mut updates, mut before) = (0.0, 0u64, 0u64);
    for line in lines {
        let train_s = line.time.as_ref().and_then(|t| t.train_s);
        let (Some(count), Some(train_s)) = (line.train_steps, train_s) else {
            continue;
        };
        if count > before {
            seconds += train_s;
            updates += count - before;
        }
        before = count;
    }
    (updates > 0).then(|| seconds / updates as f64)
}

/// What one run's directory holds, for the report.
#[derive(Debug)]
pub struct Summary {
    /// The grid point.
    pub run: Run,
    /// On-disk state.
    pub state: State,
    /// Its evaluation curve.
    pub curve: Vec<CurvePoint>,
    /// `(crashed, all)` evaluation episodes over the whole curve.
    pub crashes: (usize, usize),
    /// `(step, reward loss)` per training round.
    pub reward_loss: Vec<(u64, f64)>,
    /// The last metrics line's `(step, wall_s)`, for speed estimates.
    pub last: Option<(u64, f64)>,
    /// Seconds per gradient update ([`seconds_per_update`]).
    pub update_s: Option<f64>,
    /// Simulator steps of 0.01 s per agent step, from the run's `config.toml`.
    pub sim_per_agent: f64,
    /// What made the records, when they are made up (the run's `SYNTHETIC` marker).
    pub synthetic: Option<String>,
    /// Why the directory could not be read, if it could not.
    pub error: Option<String>,
}

impl Summary {
    /// Reads the run directory `dir` of `run`; a missing or unreadable one gives an empty summary
    /// that says why.
    pub fn read(run: &Run, dir: &Path) -> Self {
        let mut s = Self {
            run: run.clone(),
            state: state(dir),
            curve: Vec::new(),
            crashes: (0, 0),
            reward_loss: Vec::new(),
            last: None,
            update_s: None,
            sim_per_agent: crate::records::sim_steps_per_agent_step(&toml::Table::new()),
            synthetic: None,
            error: None,
        };
        if s.state == State::New {
            return s;
        }
        let read = || -> Result<_, eval::EvalError> {
            let rd = RunDir::open(dir)?;
            Ok((
                rd.read_eval()?,
                rd.read_metrics::<MetricsLine>()?,
                rd.synthetic()?,
                rd.config()?,
            ))
        };
        match read() {
            Ok((evals, metrics, synthetic, config)) => {
                s.curve = evals.records.iter().map(eval::EvalRecord::point).collect();
                let episodes = evals.records.iter().flat_map(|e| &e.episodes);
                s.crashes =
                    episodes.fold((0, 0), |(c, n), e| (c + usize::from(e.collision), n + 1));
                s.synthetic = synthetic;
                s.reward_loss = metrics
                    .records
                    .iter()
                    .filter_map(|m| Some((m.step, m.loss.reward()?)))
                    .collect();
                s.last = metrics
                    .records
                    .last()
                    .and_then(|m| Some((m.step, m.wall_s?)));
                s.update_s = seconds_per_update(&metrics.records);
                // A config that is not TOML (a hand-made test run) takes the defaults.
                if let Ok(table) = config.parse::<toml::Table>() {
                    s.sim_per_agent = crate::records::sim_steps_per_agent_step(&table);
                }
            }
            Err(e) => s.error = Some(e.to_string()),
        }
        s
    }

    /// Progress of the last evaluation.
    pub fn final_progress(&self) -> Option<f64> {
        self.curve.last().map(|p| f64::from(p.progress))
    }

    /// Reward-loss spikes ([`count_spikes`]).
    pub fn spikes(&self) -> usize {
        let loss: Vec<f64> = self.reward_loss.iter().map(|p| p.1).collect();
        count_spikes(&loss)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reward_loss_is_read_from_old_and_new_metric_names() {
        let line = |text: &str| serde_json::from_str::<MetricsLine>(text).unwrap();
        let old = line(r#"{"step":5,"loss":{"model":4.0,"reward":0.25,"pcont":0.5,"div":1.0}}"#);
        let new = line(
            r#"{"step":5,"loss":{"loss/model":4.0,"loss/reward":0.25,"loss/cont":0.5,
            "diag/div":1.0,"diag/reward_ev":0.5}}"#,
        );
        assert_eq!(old.loss.reward(), Some(0.25));
        assert_eq!(new.loss.reward(), Some(0.25));
        // A non-finite loss is written as null; a line without losses has none.
        assert_eq!(
            line(r#"{"step":5,"loss":{"loss/reward":null}}"#)
                .loss
                .reward(),
            None
        );
        assert_eq!(line(r#"{"step":5}"#).loss.reward(), None);
    }

    #[test]
    fn spikes_count_bursts_above_the_running_median() {
        // A flat curve around 1.0 with small noise: no spike.
        let mut loss: Vec<f64> = (0..40).map(|t| 1.0 + 0.05 * ((t % 3) as f64)).collect();
        assert_eq!(count_spikes(&loss), 0);
        // A one-round spike at 15 and a three-round burst at 25..28: two spikes.
        loss[15] = 2.0;
        for l in &mut loss[25..28] {
            *l = 3.0;
        }
        assert_eq!(count_spikes(&loss), 2);
        // Exactly at the threshold (1.5 x median 1.05) is not above it; just over is.
        let mut edge = vec![1.05; 12];
        edge[11] = SPIKE_FACTOR * 1.05;
        assert_eq!(count_spikes(&edge), 0);
        edge[11] += 1e-9;
        assert_eq!(count_spikes(&edge), 1);
        // A spike inside the first window is not counted: there is no reference yet.
        let mut early = vec![1.0; 20];
        early[3] = 10.0;
        assert_eq!(count_spikes(&early), 0);
        assert_eq!(count_spikes(&[]), 0);
    }

    #[test]
    fn a_falling_curve_has_no_spikes() {
        // Early training: the loss drops fast, which must not read as spikes.
        let loss: Vec<f64> = (0..100)
            .map(|t| 0.92 + 5.0 * (-(t as f64) / 10.0).exp())
            .collect();
        assert_eq!(count_spikes(&loss), 0);
    }

    #[test]
    fn update_time_skips_rounds_repeated_after_a_resume() {
        let line = |train_steps, train_s| MetricsLine {
            step: 0,
            train_steps: Some(train_steps),
            wall_s: None,
            loss: Losses::default(),
            time: Some(PhaseTimes {
                train_s: Some(train_s),
            }),
        };
        // 10 updates in 5 s, 10 in 3 s, then a resume repeats round 2 (left out), then 10 in 2 s.
        let lines = [line(10, 5.0), line(20, 3.0), line(20, 9.0), line(30, 2.0)];
        assert_eq!(seconds_per_update(&lines), Some(10.0 / 30.0));
        assert_eq!(seconds_per_update(&[]), None);
    }
}
