//! `cargo xtask race [--track NAME|PATH] [--start X,Y,YAW]`: one evaluation race of the
//! follow-the-gap driver, recorded.
//!
//! Writes `race.mcap` (open it in Foxglove Studio), `race.png` (top view, line coloured by
//! speed) and `summary.json` into the output directory.

use ::classical::FollowTheGap;
use anyhow::Context;
use racing_sim::record::{render_top_view, write_mcap, EpisodeLog, TopViewParams};
use racing_sim::{run_episode, EnvParams, EpisodeMode, RacingEnv};
use std::path::PathBuf;

use crate::cli::Flags;

pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(args, &["track", "start", "out", "seed"], &[])?;
    let track = flags.track("austria")?;
    let name = track.name.as_str();
    let seed: u64 = flags.parsed("seed", 0)?;
    let out = PathBuf::from(
        flags
            .value("out")
            .map(str::to_string)
            .unwrap_or_else(|| format!("runs/race-{name}")),
    );
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;

    let params = EnvParams::default();
    let mut env = RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Eval)?;
    let mut driver = FollowTheGap::default().with_vehicle(&params.vehicle);
    let mut log = EpisodeLog::default();
    let summary = run_episode(&mut env, &mut driver, Some(seed), |a, s| log.push(a, s))?;

    write_mcap(
        &out.join("race.mcap"),
        &log,
        &params.lidar,
        params.vehicle.lidar_offset,
    )?;
    render_top_view(
        &out.join("race.png"),
        &track,
        &log,
        &TopViewParams::default(),
    )?;
    let json = serde_json::json!({
        "track": flags.value("track").unwrap_or("austria"), "start": flags.value("start"),
        "driver": "follow_the_gap", "seed": seed, "summary": summary,
        "provenance": eval::Provenance::capture(),
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&json)? + "\n",
    )?;
    println!(
        "{name}: follow_the_gap progress {:.3} (laps {}, lap times {:?} s), collision {}, mean speed {:.2} m/s",
        summary.best_lap_progress, summary.laps, summary.lap_times, summary.collision, summary.mean_speed
    );
    println!("wrote {}/race.mcap, race.png, summary.json", out.display());
    Ok(())
}
