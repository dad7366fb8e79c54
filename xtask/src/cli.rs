//! What several tasks' flags share: a `--track` with its `--start`, and parsing one task's flags
//! from a list of strings (the tests' entry point; `main` parses them with the rest).

use std::sync::Arc;

use racing_sim::Track;

/// `--track NAME|PATH` and `--start X,Y,YAW`, for tasks that drive on one track.
#[derive(clap::Args, Clone, Debug)]
pub struct TrackFlags {
    /// A shipped track name or a path: racecar_gym folder, ROS map `.yaml`, centreline `.csv`.
    #[arg(long, value_name = "NAME|PATH", default_value = "austria")]
    pub track: String,
    /// The start pose on a user map (metres, metres, radians), for a ROS map without one.
    #[arg(long, value_name = "X,Y,YAW")]
    pub start: Option<String>,
}

impl TrackFlags {
    /// The track of `--track` and `--start`; see [`load_track`].
    pub fn load(&self) -> anyhow::Result<Arc<Track>> {
        load_track(&self.track, self.start.as_deref())
    }
}

/// The track a `--track` value names, with an optional `--start X,Y,YAW`: a shipped name or a
/// path (racecar_gym folder, ROS map `.yaml`, centreline `.csv`; see `racing_track::TrackSource`).
pub fn load_track(spec: &str, start: Option<&str>) -> anyhow::Result<Arc<Track>> {
    let start = start.map(racing_sim::track::parse_pose).transpose()?;
    Ok(Arc::new(racing_sim::track::resolve_track(spec, start)?))
}

/// The flags of task `task` parsed from `args` (the words after the task's name), as `cargo
/// xtask task args...` would parse them.
#[cfg(test)]
pub fn parse_flags<F: clap::Args + clap::FromArgMatches>(
    task: &'static str,
    args: &[String],
) -> anyhow::Result<F> {
    let command = F::augment_args(clap::Command::new(task));
    let matches = command
        .try_get_matches_from(std::iter::once(task.to_string()).chain(args.iter().cloned()))?;
    Ok(F::from_arg_matches(&matches)?)
}
