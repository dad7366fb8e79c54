//! What the `track=` argument names: a shipped track or a path to a user's map, resolved as on
//! every command line (`racing_track::TrackSource`):
//!
//! | `track=` | loaded as |
//! |---|---|
//! | a shipped name (`"austria"`) | a shipped track |
//! | a folder in the racecar_gym layout (or its `.yml`) | a racecar_gym track |
//! | a ROS `map_server` `.yaml`/`.yml`, with `start=(x, y, yaw)` or a `start_pose` key | a ROS map |
//! | an f1tenth_racetracks centreline `.csv` (`resolution=` m/px, default 0.05) | a centreline track |

use racing_sim::track::{resolve_track, TrackError, TrackSource};
use racing_sim::{Pose, Track};

use crate::error::PyEnvError;

/// Raster resolution for centreline CSVs when none is given (m/px): the shipped maps' 0.05.
pub const DEFAULT_CSV_RESOLUTION: f32 = racing_sim::track::CSV_RESOLUTION_M;

/// Loads the track `spec` names (see the module docs). `start` applies only to a ROS map and
/// `resolution` only to a centreline CSV; either given elsewhere is refused.
pub fn load_track(
    spec: &str,
    start: Option<Pose>,
    resolution: Option<f32>,
) -> Result<Track, PyEnvError> {
    let err = |e: TrackError| {
        // The two messages that name command-line flags, in the keyword arguments' words.
        PyEnvError::Track(match e {
            TrackError::NoStartPose { path } => format!(
                "{}: a ROS map has no start line: pass start=(x, y, yaw) in metres and radians, \
                 or add `start_pose: [x, y, yaw]` to the YAML",
                path.display()
            ),
            TrackError::StartNotApplicable { spec, kind } => format!(
                "start= applies only to ROS map .yaml tracks; {spec:?} is {kind}, which defines \
                 its own start line"
            ),
            other => other.to_string(),
        })
    };
    let Some(resolution) = resolution else {
        return resolve_track(spec, start).map_err(err);
    };
    match TrackSource::identify(spec, start).map_err(err)? {
        TrackSource::CentrelineCsv(path) => {
            if !(resolution.is_finite() && resolution > 0.0) {
                return Err(PyEnvError::Track(format!(
                    "resolution must be a positive number of metres per pixel, got {resolution}"
                )));
            }
            Track::from_centreline_csv(path, resolution).map_err(err)
        }
        other => Err(PyEnvError::Track(format!(
            "resolution= applies only to centreline .csv tracks, not to {spec:?} ({})",
            other.kind()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(result: Result<Track, PyEnvError>) -> String {
        match result {
            Ok(t) => panic!("expected an error, loaded {}", t.name),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_shipped_name_and_its_folder_load_the_same_track() {
        let by_name = load_track("austria", None, None).unwrap();
        let dir = racing_sim::track::tracks_dir().join("austria");
        let by_dir = load_track(dir.to_str().unwrap(), None, None).unwrap();
        assert_eq!(by_name.name, "austria");
        assert_eq!(by_name.walls, by_dir.walls);
        assert_eq!(by_name.grid_starts, by_dir.grid_starts);
    }

    #[test]
    fn an_unknown_name_lists_the_shipped_ones() {
        let m = message(load_track("austira", None, None));
        assert!(m.contains("austira") && m.contains("columbia"), "{m}");
    }

    #[test]
    fn a_missing_file_and_an_unknown_kind_are_named() {
        let m = message(load_track(
            "/nonexistent/map.yaml",
            Some(Pose::default()),
            None,
        ));
        assert!(m.contains("/nonexistent/map.yaml"), "{m}");
        let m = message(load_track("/nonexistent/map.png", None, None));
        assert!(m.contains("/nonexistent/map.png: file not found"), "{m}");
        let here = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
        let m = message(load_track(here, None, None));
        assert!(m.contains("not a track source"), "{m}");
    }

    #[test]
    fn start_and_resolution_are_refused_where_they_do_not_apply() {
        let m = message(load_track("austria", Some(Pose::default()), None));
        assert!(m.contains("start= applies only to ROS map"), "{m}");
        let m = message(load_track("austria", None, Some(0.1)));
        assert!(m.contains("resolution= applies only"), "{m}");
    }

    #[test]
    fn a_ros_map_without_start_asks_for_one() {
        let dir =
            std::env::temp_dir().join(format!("racing-sim-py-nostart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let yaml = dir.join("map.yaml");
        std::fs::write(
            &yaml,
            "image: map.png\nresolution: 0.05\norigin: [0, 0, 0]\n",
        )
        .unwrap();
        let m = message(load_track(yaml.to_str().unwrap(), None, None));
        assert!(
            m.contains("pass start=(x, y, yaw)") && m.contains("start_pose"),
            "{m}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_centreline_csv_needs_a_positive_resolution() {
        let csv = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml").replace(".toml", ".csv");
        std::fs::write(&csv, "0,0,1,1\n1,0,1,1\n0,1,1,1\n").unwrap();
        let m = message(load_track(&csv, None, Some(-1.0)));
        std::fs::remove_file(&csv).unwrap();
        assert!(m.contains("positive number of metres per pixel"), "{m}");
    }
}
