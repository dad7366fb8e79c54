//! `cargo xtask fidelity fit|responses|closed-loop|scans`: the car against racecar_gym's recorded responses.
//!
//! - `responses` prints the step-response comparison of a vehicle preset (default the shipped
//!   `racecar_gym`, `--set key=value` overriding its fields) against the recording: the figures of
//!   `docs/fidelity.md`.
//! - `fit` identifies the preset's free parameters by Nelder–Mead on the recording: first the
//!   longitudinal ones (motor, brake, drag) on the straight-line probes' speeds, then the lateral
//!   ones (cornering stiffnesses, tyre grip) on the steering probes' headings and speeds. Mass,
//!   inertia, geometry and the steering servo are measured, not fitted (see the preset's source).

use std::path::PathBuf;

use anyhow::Context;
use racing_sim::fidelity::{
    compare_scans, recorded_yaw, replay, Recorded, RecordedScans, StepSummary, SPEED_TIMES,
};
use racing_sim::lidar::LidarParams;
use racing_sim::track::WallSource;
use racing_sim::vehicle::VehicleParams;

/// The recording shipped with the repository.
const DEFAULT_DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../experiments/fidelity/data/racecar_gym_responses.json"
);

/// Closed-loop commands replayed open-loop in racecar_gym (`probe_closed_loop.py`).
const CLOSED_LOOP_DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../experiments/fidelity/data/racecar_gym_closed_loop.json"
);

/// What `cargo xtask fidelity` compares or fits.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Identify the preset's free parameters on the recording.
    Fit,
    /// The step-response comparison of a preset against the recording.
    Responses,
    /// Drivers' closed-loop commands from racecar_gym replayed open-loop here.
    ClosedLoop,
    /// racecar_gym's recorded scans of every track against this simulator's LiDAR.
    Scans,
}

/// The flags of `cargo xtask fidelity`.
#[derive(clap::Args, Debug)]
pub struct FidelityFlags {
    /// What to do.
    #[arg(value_enum)]
    mode: Mode,
    /// The recorded responses [default: the committed recording of the mode].
    #[arg(long, value_name = "FILE")]
    data: Option<PathBuf>,
    /// The vehicle preset compared (racecar_gym or f1tenth_gym).
    #[arg(
        long,
        value_name = "racecar_gym|f1tenth_gym",
        default_value = "racecar_gym"
    )]
    preset: String,
    /// A field of the preset overridden, as `[env.vehicle]` would set it (repeatable).
    #[arg(long, value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Compares the car with racecar_gym's recording, or fits it to it.
pub fn run(flags: &FidelityFlags) -> anyhow::Result<()> {
    let mode = flags.mode;
    let default = match mode {
        Mode::ClosedLoop => CLOSED_LOOP_DATA,
        _ => DEFAULT_DATA,
    };
    let data = flags.data.clone().unwrap_or_else(|| PathBuf::from(default));
    let recorded = Recorded::load(&data)?;
    // `[env.vehicle]` as a config would write it: the preset, then each `--set key=value`.
    let mut table = format!("preset = \"{}\"\n", flags.preset);
    for set in &flags.set {
        table.push_str(set);
        table.push('\n');
    }
    let params: VehicleParams =
        toml::from_str(&table).with_context(|| format!("the vehicle table\n{table}"))?;
    match mode {
        Mode::Responses => {
            print_responses(&params, &recorded);
            Ok(())
        }
        Mode::ClosedLoop => {
            print_closed_loop(&params, &recorded);
            Ok(())
        }
        Mode::Scans => print_scans(),
        Mode::Fit => {
            let closed = Recorded::load(std::path::Path::new(CLOSED_LOOP_DATA))?;
            let fitted = fit(&params, &recorded, Some(&closed));
            print_params(&fitted);
            print_responses(&fitted, &recorded);
            Ok(())
        }
    }
}

/// The probe groups whose speeds the longitudinal fit matches.
fn is_longitudinal(group: &str) -> bool {
    ["throttle_", "brake_", "coast"]
        .iter()
        .any(|p| group.starts_with(p))
}

/// The probe groups whose headings the lateral fit matches.
fn is_lateral(group: &str) -> bool {
    ["steer_step_", "lock_from_rest_", "sine_"]
        .iter()
        .any(|p| group.starts_with(p))
}

/// Every 5th step: 20 Hz is finer than any response the probes excite.
const SAMPLE_EVERY: usize = 5;

/// Squared error of `params` on the probes selected by `pick`: speed (m/s) always, heading (rad)
/// with weight `yaw_weight`. Repetitions of a group are averaged first (the PyBullet car bounces
/// and the same command gives a few per cent of spread).
fn loss(params: &VehicleParams, r: &Recorded, pick: fn(&str) -> bool, yaw_weight: f32) -> f64 {
    let mut groups: Vec<&str> = r.probes.iter().map(|p| p.group()).collect();
    groups.dedup();
    let mut total = 0.0f64;
    for g in groups.into_iter().filter(|g| pick(g)) {
        // The full-throttle run and full lock from rest carry the headline figures.
        let weight = if g == "throttle_1.0" || g.starts_with("lock_from_rest_") {
            4.0
        } else {
            1.0
        };
        let reps: Vec<_> = r.group(g).collect();
        let n = reps[0].t.len();
        let ours = replay(params, reps[0], r.dt);
        let speeds: Vec<Vec<f32>> = reps.iter().map(|p| p.speed()).collect();
        let yaws: Vec<Vec<f32>> = reps.iter().map(|p| recorded_yaw(p)).collect();
        for k in (0..n).step_by(SAMPLE_EVERY) {
            let mean = |s: &[Vec<f32>]| s.iter().map(|v| v[k]).sum::<f32>() / s.len() as f32;
            let dv = ours.speed[k] - mean(&speeds);
            let dyaw = ours.yaw[k] - mean(&yaws);
            total += f64::from(weight * (dv * dv + yaw_weight * dyaw * dyaw));
        }
    }
    total
}

/// One fitted parameter: how to read and write it, and its lower bound.
struct Free {
    name: &'static str,
    get: fn(&VehicleParams) -> f32,
    set: fn(&mut VehicleParams, f32),
    min: f32,
}

macro_rules! free {
    ($field:ident, $min:expr) => {
        Free {
            name: stringify!($field),
            get: |p| p.$field,
            set: |p, v| p.$field = v,
            min: $min,
        }
    };
}

/// The longitudinal parameters: motor, brakes, drag.
fn longitudinal() -> [Free; 6] {
    [
        free!(max_accel, 0.1),
        free!(drive_floor, 0.0),
        free!(drive_knee, 0.001),
        free!(max_brake, 0.0),
        free!(drag_linear, 0.0),
        free!(drag_quadratic, 0.0),
    ]
}

/// The lateral parameters: tyres and their lag, the traction turn, the kinematic switch.
fn lateral() -> [Free; 7] {
    [
        free!(cs_front, 0.1),
        free!(cs_rear, 0.1),
        free!(lateral_grip, 0.05),
        free!(tyre_lag, 0.0),
        free!(traction_turn_gain, 0.0),
        free!(traction_turn_onset, 0.0),
        free!(kinematic_below, 0.1),
    ]
}

/// Squared yaw-rate error (rad/s) over every probe of `r`, every [`SAMPLE_EVERY`]th step: the
/// closed-loop commands' probes, whose headings drift apart over 20 s but whose yaw rates
/// follow the commands, and which carry the timing of the turn-in.
fn yaw_rate_loss(params: &VehicleParams, r: &Recorded) -> f64 {
    r.probes
        .iter()
        .map(|probe| {
            let ours = replay(params, probe, r.dt);
            (0..probe.t.len())
                .step_by(SAMPLE_EVERY)
                .map(|k| f64::from(ours.yaw_rate[k] - probe.yaw_rate[k]).powi(2))
                .sum::<f64>()
        })
        .sum()
}

/// Fits the longitudinal, then the lateral parameters of `start`; with `closed`, the lateral
/// stage also matches the yaw rates of the closed-loop commands.
fn fit(start: &VehicleParams, r: &Recorded, closed: Option<&Recorded>) -> VehicleParams {
    let theirs = StepSummary::recorded(r);
    let params = fit_stage(start, &longitudinal(), |p| {
        loss(p, r, is_longitudinal, 0.0) + headline_loss(p, r, &theirs, Headline::Speeds)
    });
    fit_stage(&params, &lateral(), |p| {
        loss(p, r, is_lateral, 4.0)
            + headline_loss(p, r, &theirs, Headline::Yaw)
            + closed.map_or(0.0, |c| yaw_rate_loss(p, c))
    })
}

/// Which headline figures a stage is held to: the longitudinal parameters cannot move the yaw
/// after 0.3 s at full lock without moving the speeds too.
#[derive(Clone, Copy, PartialEq)]
enum Headline {
    Speeds,
    Yaw,
}

/// The headline figures ([`StepSummary`]) as a penalty: 100 × the squared relative errors, so that
/// a few per cent weigh as much as the whole-trace errors.
fn headline_loss(p: &VehicleParams, r: &Recorded, theirs: &StepSummary, which: Headline) -> f64 {
    let ours = StepSummary::replayed(p, r);
    let rel = |a: f32, b: f32| f64::from((b - a) / a).powi(2);
    let figures = match which {
        Headline::Speeds => {
            (0..SPEED_TIMES.len())
                .map(|i| rel(theirs.speed_at[i], ours.speed_at[i]))
                .sum::<f64>()
                + rel(theirs.top_speed, ours.top_speed)
        }
        Headline::Yaw => rel(theirs.yaw_after_lock, ours.yaw_after_lock),
    };
    100.0 * figures
}

fn fit_stage(
    start: &VehicleParams,
    free: &[Free],
    objective: impl Fn(&VehicleParams) -> f64,
) -> VehicleParams {
    let build = |x: &[f64]| {
        let mut p = start.clone();
        for (f, v) in free.iter().zip(x) {
            (f.set)(&mut p, (*v as f32).max(f.min));
        }
        p
    };
    let x0: Vec<f64> = free.iter().map(|f| f64::from((f.get)(start))).collect();
    let (best, value) = nelder_mead(&x0, |x| objective(&build(x)), 600);
    let before = objective(start);
    println!(
        "fitted {}: loss {before:.4} -> {value:.4}",
        free.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
    );
    build(&best)
}

/// Nelder–Mead simplex minimisation from `x0` (initial steps 10 % of each coordinate), standard
/// coefficients, `iterations` steps.
fn nelder_mead(x0: &[f64], f: impl Fn(&[f64]) -> f64, iterations: usize) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((x0.to_vec(), f(x0)));
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += if x[i].abs() > 1e-6 { 0.1 * x[i] } else { 0.01 };
        let v = f(&x);
        simplex.push((x, v));
    }
    let lerp = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect()
    };
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let worst = simplex[n].clone();
        let reflected = lerp(&centroid, &worst.0, -1.0);
        let fr = f(&reflected);
        if fr < simplex[0].1 {
            let expanded = lerp(&centroid, &worst.0, -2.0);
            let fe = f(&expanded);
            simplex[n] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (reflected, fr);
        } else {
            let contracted = lerp(&centroid, &worst.0, 0.5);
            let fc = f(&contracted);
            if fc < worst.1 {
                simplex[n] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for entry in simplex.iter_mut().skip(1) {
                    let x = lerp(&best, &entry.0, 0.5);
                    let v = f(&x);
                    *entry = (x, v);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.swap_remove(0)
}

fn print_params(p: &VehicleParams) {
    println!("\nfitted parameters:");
    for f in longitudinal().iter().chain(&lateral()) {
        println!("  {} = {:.4}", f.name, (f.get)(p));
    }
}

/// The comparison table of `docs/fidelity.md`, and the per-group errors.
fn print_responses(p: &VehicleParams, r: &Recorded) {
    let theirs = StepSummary::recorded(r);
    let ours = StepSummary::replayed(p, r);
    println!("\nracing-sim ({:?} preset) against {}", p.preset, r.source);
    println!("| figure | racecar_gym | racing-sim | difference |");
    println!("|---|---|---|---|");
    let row = |name: String, a: f32, b: f32| {
        println!(
            "| {name} | {a:.3} | {b:.3} | {:+.1} % |",
            100.0 * (b - a) / a
        );
    };
    for (i, t) in SPEED_TIMES.iter().enumerate() {
        row(
            format!("speed at {t} s, full throttle (m/s)"),
            theirs.speed_at[i],
            ours.speed_at[i],
        );
    }
    row("top speed (m/s)".into(), theirs.top_speed, ours.top_speed);
    row(
        "yaw after 0.3 s at full lock from rest (rad)".into(),
        theirs.yaw_after_lock,
        ours.yaw_after_lock,
    );
    println!("\n| probe | speed at end: racecar_gym / racing-sim (m/s) | heading at end (rad) |");
    println!("|---|---|---|");
    let mut groups: Vec<&str> = r.probes.iter().map(|p| p.group()).collect();
    groups.dedup();
    for g in groups {
        let reps: Vec<_> = r.group(g).collect();
        let last = reps[0].t.len() - 1;
        let mean = |f: &dyn Fn(&racing_sim::fidelity::Probe) -> f32| {
            reps.iter().map(|p| f(p)).sum::<f32>() / reps.len() as f32
        };
        let v_rg = mean(&|p| p.speed()[last]);
        let yaw_rg = mean(&|p| recorded_yaw(p)[last]);
        let ours = replay(p, reps[0], r.dt);
        println!(
            "| {g} | {v_rg:.2} / {:.2} | {yaw_rg:+.2} / {:+.2} |",
            ours.speed[last], ours.yaw[last]
        );
    }
}

/// Drivers' closed-loop commands replayed open-loop: mean speed over 5 s windows and mean
/// |yaw rate| over the whole probe, racecar_gym against racing-sim.
fn print_closed_loop(p: &VehicleParams, r: &Recorded) {
    println!("\nracing-sim ({:?} preset) against {}", p.preset, r.source);
    println!("| probe | mean speed per 5 s: racecar_gym / racing-sim (m/s) | whole probe | mean abs yaw rate (rad/s) | racing-sim's yaw rate leads by |");
    println!("|---|---|---|---|---|");
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    for probe in &r.probes {
        let theirs = probe.speed();
        let ours = replay(p, probe, r.dt);
        let window = (5.0 / r.dt).round() as usize;
        let windows: Vec<String> = theirs
            .chunks(window)
            .zip(ours.speed.chunks(window))
            .map(|(a, b)| format!("{:.2} / {:.2}", mean(a), mean(b)))
            .collect();
        let abs = |v: &[f32]| mean(&v.iter().map(|x| x.abs()).collect::<Vec<_>>());
        let (a, b) = (mean(&theirs), mean(&ours.speed));
        println!(
            "| {} | {} | {a:.3} / {b:.3} ({:+.1} %) | {:.3} / {:.3} | {:.2} s |",
            probe.name,
            windows.join(", "),
            100.0 * (b - a) / a,
            abs(&probe.yaw_rate),
            abs(&ours.yaw_rate),
            lead(&probe.yaw_rate, &ours.yaw_rate, 30) as f32 * r.dt
        );
    }
}

/// The shift `k` (in steps, `|k| <= max`) that best aligns `ours[t]` with `theirs[t + k]`
/// (largest correlation): positive when `ours` leads.
fn lead(theirs: &[f32], ours: &[f32], max: isize) -> isize {
    let n = theirs.len().min(ours.len()) as isize;
    let score = |k: isize| -> f64 {
        (0.max(-k)..n.min(n - k))
            .map(|t| f64::from(ours[t as usize]) * f64::from(theirs[(t + k) as usize]))
            .sum()
    };
    (-max..=max)
        .max_by(|&a, &b| score(a).total_cmp(&score(b)))
        .unwrap_or(0)
}

/// The recorded scans of every track against this simulator's LiDAR: racecar_gym's layout on the
/// mesh walls (the calibrated simulator) and the ROS layout on the raster walls (the first one).
fn print_scans() -> anyhow::Result<()> {
    let data = std::path::Path::new(DEFAULT_DATA)
        .parent()
        .context("the data folder")?
        .to_path_buf();
    println!(
        "| track | simulator | rays | median | p95 | within 2 cm | median bias | tail near a wall |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for track in ["austria", "columbia", "treitlstrasse", "treitlstrasse_v2"] {
        let recorded = RecordedScans::load(&data.join(format!("scans_{track}")))?;
        let loaded = racing_sim::Track::load(track)?;
        let ros = LidarParams {
            noise: 0.0,
            ..LidarParams::default()
        };
        for (name, walls, lidar) in [
            (
                "racecar_gym layout, mesh walls",
                WallSource::Mesh,
                recorded.lidar(),
            ),
            ("ROS layout, raster walls", WallSource::Raster, ros),
        ] {
            let c = compare_scans(&recorded, &loaded, walls, lidar);
            println!(
                "| {track} | {name} | {} | {:.3} m | {:.3} m | {:.1} % | {:+.3} m | {:.0} % |",
                c.rays,
                c.median,
                c.p95,
                100.0 * c.within_2cm,
                c.median_bias,
                100.0 * c.tail_near_wall
            );
        }
    }
    Ok(())
}
