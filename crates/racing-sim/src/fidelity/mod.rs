//! The car against racecar_gym's: recorded PyBullet responses, replayed through [`Vehicle`].
//!
//! `experiments/fidelity/probe_racecar_gym.py` drives racecar_gym's racecar open-loop (throttle
//! and brake steps, coasting, steering steps at three speeds, full lock from rest, steering sines)
//! on a wall-free floor and logs its state every 0.01 s. [`Recorded::load`] reads that file;
//! [`replay`] drives this simulator's car with the same commands, and [`StepSummary`] condenses
//! either into the figures `docs/fidelity.md` compares. The fit of the `racecar_gym` preset
//! (`cargo xtask fidelity fit`) minimises the distance between the two.
//!
//! racecar_gym turns right for a positive steering command (its servo targets `−angle`); this
//! simulator turns left. [`replay`] negates the recorded command, so both cars turn the same way
//! and their yaw angles compare directly.

use std::path::Path;

use serde::Deserialize;

use crate::track::Pose;
use crate::vehicle::{Vehicle, VehicleParams};
use crate::SimError;

/// One recorded probe: the commands and racecar_gym's response, one entry per physics step.
#[derive(Clone, Debug, Deserialize)]
pub struct Probe {
    /// The probe's name, e.g. `throttle_1.0_r2` (the `_rN` suffix numbers repetitions).
    #[serde(skip)]
    pub name: String,
    /// Time (s).
    pub t: Vec<f32>,
    /// Motor command in `[-1, 1]`.
    pub motor: Vec<f32>,
    /// Steering command in `[-1, 1]`, racecar_gym's sign (+1 turns right).
    pub steering: Vec<f32>,
    /// Heading (rad), counter-clockwise.
    pub yaw: Vec<f32>,
    /// Forward speed in the body frame (m/s).
    pub vx: Vec<f32>,
    /// Leftward speed in the body frame (m/s).
    pub vy: Vec<f32>,
    /// Yaw rate (rad/s).
    pub yaw_rate: Vec<f32>,
}

impl Probe {
    /// The probe's name without its repetition suffix.
    pub fn group(&self) -> &str {
        match self.name.rsplit_once("_r") {
            Some((head, n)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => head,
            _ => &self.name,
        }
    }

    /// Speed over ground at every step (m/s).
    pub fn speed(&self) -> Vec<f32> {
        self.vx
            .iter()
            .zip(&self.vy)
            .map(|(x, y)| x.hypot(*y))
            .collect()
    }
}

/// A file of recorded probes.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// Where the data came from (simulator, version, world).
    pub source: String,
    /// Physics step of the recording (s).
    pub dt: f32,
    /// The probes, sorted by name.
    pub probes: Vec<Probe>,
}

#[derive(Deserialize)]
struct RecordedFile {
    source: String,
    dt: f32,
    probes: std::collections::BTreeMap<String, Probe>,
}

impl Recorded {
    /// Reads a file written by `probe_racecar_gym.py`.
    ///
    /// # Errors
    /// [`SimError::Data`] naming the file: unreadable, not such JSON, or a probe whose series
    /// differ in length.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let bad = |why: String| SimError::Data {
            path: path.into(),
            why,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let file: RecordedFile = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        let mut probes = Vec::with_capacity(file.probes.len());
        for (name, mut probe) in file.probes {
            let n = probe.t.len();
            let lengths = [
                probe.motor.len(),
                probe.steering.len(),
                probe.yaw.len(),
                probe.vx.len(),
                probe.vy.len(),
                probe.yaw_rate.len(),
            ];
            if n < 2 || lengths.iter().any(|&l| l != n) {
                return Err(bad(format!("probe `{name}`: series of unequal length")));
            }
            probe.name = name;
            probes.push(probe);
        }
        if file.dt.is_nan() || file.dt <= 0.0 {
            return Err(bad(format!("dt = {} is not a positive step", file.dt)));
        }
        Ok(Self {
            source: file.source,
            dt: file.dt,
            probes,
        })
    }

    /// The probes of a group (all repetitions of one command sequence).
    pub fn group<'a>(&'a self, group: &'a str) -> impl Iterator<Item = &'a Probe> + 'a {
        self.probes.iter().filter(move |p| p.group() == group)
    }
}

/// This simulator's response to a probe's commands.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Speed over ground at every step (m/s).
    pub speed: Vec<f32>,
    /// Heading (rad), unwrapped, from 0 at the start.
    pub yaw: Vec<f32>,
    /// Yaw rate (rad/s).
    pub yaw_rate: Vec<f32>,
}

/// Drives `params`' car from rest on an empty floor with the commands of `probe` (steering
/// negated into this simulator's sign), logging the state before each command as the recording
/// does.
pub fn replay(params: &VehicleParams, probe: &Probe, dt: f32) -> Trace {
    let mut car = Vehicle::new(params.clone(), &[], dt, Pose::default());
    let n = probe.t.len();
    let mut trace = Trace {
        speed: Vec::with_capacity(n),
        yaw: Vec::with_capacity(n),
        yaw_rate: Vec::with_capacity(n),
    };
    let mut unwrapped = 0.0f32;
    let mut last = car.pose().yaw;
    for k in 0..n {
        let v = car.body_velocity();
        let yaw = car.pose().yaw;
        unwrapped += wrap_angle(yaw - last);
        last = yaw;
        trace.speed.push(v.speed());
        trace.yaw.push(unwrapped);
        trace.yaw_rate.push(v.yaw_rate);
        car.step(probe.motor[k], -probe.steering[k]);
    }
    trace
}

/// `a` wrapped into `(−π, π]`.
fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f32::consts::PI {
        w - tau
    } else {
        w
    }
}

/// The recorded heading of a probe, unwrapped, from 0 at the start.
pub fn recorded_yaw(probe: &Probe) -> Vec<f32> {
    let mut out = Vec::with_capacity(probe.yaw.len());
    let mut acc = 0.0f32;
    for (k, y) in probe.yaw.iter().enumerate() {
        if k > 0 {
            acc += wrap_angle(y - probe.yaw[k - 1]);
        }
        out.push(acc);
    }
    out
}

/// Times (s) at which [`StepSummary::speed_at`] samples the full-throttle run.
pub const SPEED_TIMES: [f32; 4] = [0.5, 1.0, 2.0, 3.0];

/// The figures of the step-response comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSummary {
    /// Speed at [`SPEED_TIMES`] under full throttle from rest (m/s).
    pub speed_at: [f32; 4],
    /// Top speed: the mean over the last second of 5 s at full throttle (m/s).
    pub top_speed: f32,
    /// |yaw| after 0.3 s of full throttle at full lock from rest (rad).
    pub yaw_after_lock: f32,
}

/// The mean of `f` over the probes of `group` (panics on an empty group: the recorded file
/// always has these groups, and a test says so).
fn group_mean(recorded: &Recorded, group: &str, f: impl Fn(&Probe) -> f32) -> f32 {
    let values: Vec<f32> = recorded.group(group).map(f).collect();
    assert!(!values.is_empty(), "no probe `{group}` recorded");
    values.iter().sum::<f32>() / values.len() as f32
}

/// Index of time `t` in a series at step `dt`.
fn at(t: f32, dt: f32) -> usize {
    (t / dt).round() as usize
}

/// Mean of `series` over `[t0, t1]`.
fn mean_over(series: &[f32], t0: f32, t1: f32, dt: f32) -> f32 {
    let (a, b) = (at(t0, dt), at(t1, dt).min(series.len() - 1));
    series[a..=b].iter().sum::<f32>() / (b - a + 1) as f32
}

impl StepSummary {
    /// racecar_gym's figures: means over the repetitions (and over both lock directions).
    pub fn recorded(r: &Recorded) -> Self {
        let dt = r.dt;
        let speed_at = SPEED_TIMES.map(|t| group_mean(r, "throttle_1.0", |p| p.speed()[at(t, dt)]));
        let top_speed = group_mean(r, "throttle_1.0", |p| mean_over(&p.speed(), 4.0, 5.0, dt));
        let lock = |g| group_mean(r, g, |p| recorded_yaw(p)[at(0.3, dt)].abs());
        Self {
            speed_at,
            top_speed,
            yaw_after_lock: 0.5 * (lock("lock_from_rest_1.0") + lock("lock_from_rest_-1.0")),
        }
    }

    /// The same figures for `params`' car, driven with the recorded commands.
    pub fn replayed(params: &VehicleParams, r: &Recorded) -> Self {
        let dt = r.dt;
        fn first<'a>(r: &'a Recorded, g: &'a str) -> &'a Probe {
            r.group(g)
                .next()
                .unwrap_or_else(|| panic!("no probe `{g}` recorded"))
        }
        let throttle = replay(params, first(r, "throttle_1.0"), dt);
        let lock = replay(params, first(r, "lock_from_rest_1.0"), dt);
        Self {
            speed_at: SPEED_TIMES.map(|t| throttle.speed[at(t, dt)]),
            top_speed: mean_over(&throttle.speed, 4.0, 5.0, dt),
            yaw_after_lock: lock.yaw[at(0.3, dt)].abs(),
        }
    }
}

mod scans;
pub use scans::{compare_scans, RecordedScans, ScanComparison};
