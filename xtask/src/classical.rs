//! `cargo xtask classical`: every classical controller on every shipped evaluation track, from the
//! grid start for one evaluation episode (40 s, seed 0), as a markdown table.
//!
//! Tracks are shipped names or paths, as `racing_track::TrackSource` reads them; the flags are
//! [`ClassicalFlags`].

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

/// The flags of `cargo xtask classical`.
#[derive(clap::Args, Debug)]
pub struct ClassicalFlags {
    /// Print one JSON object per row instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the markdown table to this file.
    #[arg(long, value_name = "FILE")]
    out: Option<String>,
    /// The tracks, comma-separated: shipped names or paths to user maps [default: the paper's
    /// three].
    #[arg(
        long,
        alias = "track",
        value_name = "NAME|PATH,...",
        value_delimiter = ','
    )]
    tracks: Vec<String>,
    /// The start pose on a ROS map without one.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
    /// The controllers, comma-separated [default: all five].
    #[arg(long, value_name = "NAME,...", value_delimiter = ',', value_parser = CONTROLLERS)]
    controllers: Vec<String>,
}

/// Drives every selected controller on every selected track and prints the table.
pub fn run(flags: &ClassicalFlags) -> anyhow::Result<()> {
    let json = flags.json;
    let or_default = |given: &[String], default: &[&str]| -> Vec<String> {
        if given.is_empty() {
            default.iter().map(|s| s.to_string()).collect()
        } else {
            given.to_vec()
        }
    };
    let tracks = or_default(&flags.tracks, &TRACKS);
    let controllers = or_default(&flags.controllers, &CONTROLLERS);
    let start = flags.start.as_deref();

    let mut rows = Vec::new();
    for spec in &tracks {
        let track = crate::cli::load_track(spec, start)?;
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
    if let Some(path) = &flags.out {
        std::fs::write(path, &table).with_context(|| format!("writing {path}"))?;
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
