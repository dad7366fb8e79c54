//! `cargo xtask race`: one evaluation race of the
//! follow-the-gap driver, recorded.
//!
//! Writes `race.mcap` (open it in Foxglove Studio), `race.png` (top view, line coloured by
//! speed) and `summary.json` into the output directory.

use ::classical::FollowTheGap;
use anyhow::Context;
use racing_sim::record::{render_top_view, write_mcap, EpisodeLog, TopViewParams};
use racing_sim::{run_episode, EnvParams, EpisodeMode, RacingEnv};
use std::path::PathBuf;

use crate::cli::TrackFlags;

/// The flags of `cargo xtask race`.
#[derive(clap::Args, Debug)]
pub struct RaceFlags {
    #[command(flatten)]
    track: TrackFlags,
    /// The output directory [default: runs/race-<track>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The episode's seed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
}

/// Races follow-the-gap once and writes its recording.
pub fn run(flags: &RaceFlags) -> anyhow::Result<()> {
    let track = flags.track.load()?;
    let name = track.name.as_str();
    let seed = flags.seed;
    let out = flags
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/race-{name}")));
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
        "track": flags.track.track, "start": flags.track.start,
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
