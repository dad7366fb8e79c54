//! `cargo xtask classical`: every classical controller on every shipped evaluation track, from the
//! grid start for one evaluation episode (40 s, seed 0), as a markdown table.
//!
//! Flags: `--json` prints one JSON object per line instead of the table; `--out FILE` also writes
//! the markdown table to FILE; `--tracks a,b` (shipped names or paths, see `racing_track::TrackSource`;
//! `--start X,Y,YAW` for a ROS map) and `--controllers x,y` select subsets.

use std::sync::Arc;
use std::time::Instant;

use ::classical::{
    DisparityExtender, FollowTheGap, Mpc, MpcParams, PurePursuit, PurePursuitParams,
    SolveTimeStats, VectorPursuit, VectorPursuitParams,
};
use anyhow::{bail, Context};
use racing_sim::vehicle::VehicleParams;
use racing_sim::{run_episode, EnvParams, EpisodeMode, EpisodeSummary, Policy, RacingEnv, Track};

/// Tracks of the paper's evaluation.
pub(crate) const TRACKS: [&str; 3] = ["austria", "columbia", "treitlstrasse"];

/// Controllers in table order.
pub(crate) const CONTROLLERS: [&str; 5] = [
    "follow_the_gap",
    "disparity_extender",
    "pure_pursuit",
    "vector_pursuit",
    "mpc",
];

/// One table row.
struct Row {
    controller: String,
    track: String,
    summary: EpisodeSummary,
    /// Per-step MPC computation times, for the MPC only.
    mpc_times: Option<SolveTimeStats>,
    /// MPC steps that fell back, for the MPC only.
    fallbacks: Option<u32>,
    /// Wall-clock time of the episode (s).
    wall: f64,
}

/// Runs the task with the arguments after `classical`.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let mut json = false;
    let mut out = None;
    let mut tracks: Vec<String> = TRACKS.iter().map(|s| s.to_string()).collect();
    let mut start = None;
    let mut controllers: Vec<String> = CONTROLLERS.iter().map(|s| s.to_string()).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str| {
            it.next()
                .cloned()
                .with_context(|| format!("{flag} needs a value"))
        };
        match a.as_str() {
            "--json" => json = true,
            "--out" => out = Some(value("--out")?),
            "--tracks" | "--track" => tracks = value(a)?.split(',').map(String::from).collect(),
            "--start" => start = Some(value("--start")?),
            "--controllers" => {
                controllers = value("--controllers")?
                    .split(',')
                    .map(String::from)
                    .collect()
            }
            other => bail!(
                "unknown argument {other:?}; usage: cargo xtask classical [--json] [--out FILE] \
                 [--tracks NAME|PATH,...] [--start X,Y,YAW] [--controllers {}]",
                CONTROLLERS.join(",")
            ),
        }
    }
    if let Some(c) = controllers
        .iter()
        .find(|c| !CONTROLLERS.contains(&c.as_str()))
    {
        bail!(
            "unknown controller {c:?}; known: {}",
            CONTROLLERS.join(", ")
        );
    }

    let mut rows = Vec::new();
    for spec in &tracks {
        let track = crate::cli::load_track(spec, start.as_deref())?;
        let name = &track.name;
        for controller in &controllers {
            let row = run_one(controller, &track)?;
            if json {
                println!("{}", row_json(&row));
            } else {
                eprintln!(
                    "{controller} on {name}: {:.2} laps",
                    row.summary.best_lap_progress
                );
            }
            rows.push(row);
        }
    }
    let table = format!("{}\n{}\n", markdown(&rows), eval::Provenance::capture());
    if !json {
        print!("{table}");
    }
    if let Some(path) = out {
        std::fs::write(&path, &table).with_context(|| format!("writing {path}"))?;
    }
    Ok(())
}

/// One evaluation episode of `controller` on `track`.
fn run_one(controller: &str, track: &Arc<Track>) -> anyhow::Result<Row> {
    let params = EnvParams::default();
    let vehicle = params.vehicle.clone();
    let mut env = RacingEnv::new(track.clone(), params, EpisodeMode::Eval)?;
    let start = Instant::now();
    let mut episode = |policy: &mut dyn Policy| run_episode(&mut env, policy, Some(0), |_, _| {});
    let (summary, mpc_times, fallbacks) = match controller {
        "mpc" => {
            let mut mpc = Mpc::new(MpcParams::default(), track.clone()).with_vehicle(&vehicle);
            let s = episode(&mut mpc)?;
            (s, mpc.solve_time_stats(), Some(mpc.fallbacks()))
        }
        other => {
            let mut policy = driver(other, track, &vehicle)?;
            (episode(policy.as_mut())?, None, None)
        }
    };
    Ok(Row {
        controller: controller.to_string(),
        track: track.name.clone(),
        summary,
        mpc_times,
        fallbacks,
        wall: start.elapsed().as_secs_f64(),
    })
}

/// The classical driver `name` (one of [`CONTROLLERS`]) with default parameters, for `track`,
/// driving the car `vehicle` (the environment's).
pub(crate) fn driver(
    name: &str,
    track: &Arc<Track>,
    vehicle: &VehicleParams,
) -> anyhow::Result<Box<dyn Policy>> {
    Ok(match name {
        "follow_the_gap" => Box::new(FollowTheGap::default().with_vehicle(vehicle)),
        "disparity_extender" => Box::new(DisparityExtender::default().with_vehicle(vehicle)),
        "pure_pursuit" => Box::new(
            PurePursuit::new(PurePursuitParams::default(), track.clone()).with_vehicle(vehicle),
        ),
        "vector_pursuit" => Box::new(
            VectorPursuit::new(VectorPursuitParams::default(), track.clone()).with_vehicle(vehicle),
        ),
        "mpc" => Box::new(Mpc::new(MpcParams::default(), track.clone()).with_vehicle(vehicle)),
        other => bail!(
            "unknown controller {other:?}; known: {}",
            CONTROLLERS.join(", ")
        ),
    })
}

fn row_json(r: &Row) -> serde_json::Value {
    serde_json::json!({
        "controller": r.controller,
        "track": r.track,
        "summary": r.summary,
        "mpc_solve_ms": r.mpc_times,
        "mpc_fallbacks": r.fallbacks,
        "wall_s": r.wall,
    })
}

fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| controller | track | best progress (laps) | laps | first / best lap (s) | collision | \
         mean speed (m/s) | MPC solve median / p99 (ms) | MPC fallbacks |\n\
         |---|---|---:|---:|---:|---|---:|---:|---:|\n",
    );
    for r in rows {
        let e = &r.summary;
        let laps = match (
            e.lap_times.first(),
            e.lap_times.iter().copied().reduce(f32::min),
        ) {
            (Some(first), Some(best)) => format!("{first:.2} / {best:.2}"),
            _ => "–".into(),
        };
        let collision = if e.collision {
            format!("yes ({:.1} s)", e.time)
        } else {
            "no".into()
        };
        let timing = r
            .mpc_times
            .map(|t| format!("{:.2} / {:.2}", t.median_ms, t.p99_ms))
            .unwrap_or_else(|| "–".into());
        let fallbacks = r
            .fallbacks
            .map(|f| f.to_string())
            .unwrap_or_else(|| "–".into());
        s += &format!(
            "| {} | {} | {:.3} | {} | {} | {} | {:.2} | {} | {} |\n",
            r.controller,
            r.track,
            e.best_lap_progress,
            e.laps,
            laps,
            collision,
            e.mean_speed,
            timing,
            fallbacks
        );
    }
    s
}
