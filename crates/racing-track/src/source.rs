//! One resolver for a `--track` value, shared by every command line: a shipped track's name or a
//! path to a user's map.
//!
//! | `--track` value | loaded with |
//! |---|---|
//! | a name under [`tracks_dir`](crate::tracks_dir), e.g. `austria` | [`Track::load`] |
//! | a folder in the racecar_gym layout (or its track YAML, which has a `map:` key); its walls from `walls.obj` or `meshes/Walls.obj` when it has one | [`Track::from_dir`] |
//! | a ROS `map_server` YAML (it has an `image:` key) | [`Track::from_ros_map`] |
//! | an f1tenth_racetracks centreline `.csv` | [`Track::from_centreline_csv`] |
//!
//! A ROS map carries no start line, so its start pose comes from `--start X,Y,YAW`, or else from
//! a `start_pose: [x, y, yaw]` key in the YAML (`map_server` ignores keys it does not know), or
//! the load fails with an error that asks for one. `--start` applies only to ROS maps: the other
//! sources define their own start line, and a `--start` beside them is refused rather than
//! silently ignored.

use std::path::{Path, PathBuf};

use serde_yaml::Value;

use super::{load::tracks_dir, Pose, Track, TrackError};

/// Raster resolution used for centreline CSVs (m/px): the resolution of the shipped racecar_gym
/// maps, fine enough that a 0.3 m car spans six pixels.
pub const CSV_RESOLUTION_M: f32 = 0.05;

/// Where a track comes from: what a `--track` value names, before anything heavy is loaded.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackSource {
    /// A shipped track, by name.
    Shipped(String),
    /// A folder in the racecar_gym layout.
    Folder(PathBuf),
    /// A ROS `map_server` YAML with the start pose it will use (`None`: none given or found).
    RosMap {
        /// The YAML file.
        yaml: PathBuf,
        /// The start/finish line.
        start: Option<Pose>,
    },
    /// An f1tenth_racetracks centreline CSV.
    CentrelineCsv(PathBuf),
}

impl TrackSource {
    /// Identifies what `spec` names; `start` is the `--start` pose, if one was given.
    ///
    /// Errors: a path that does not exist (or a bare word that is neither a shipped name nor a
    /// path: the error lists the shipped names), a file of an unknown kind, a YAML file that is
    /// neither a ROS map nor a racecar_gym track, a ROS map without a start pose, or `start` given
    /// for a source that defines its own.
    pub fn identify(spec: &str, start: Option<Pose>) -> Result<TrackSource, TrackError> {
        Self::identify_in(Path::new(""), spec, start)
    }

    /// [`TrackSource::identify`] with a relative path taken relative to `base` instead of the
    /// working directory (a shipped name stays a name); the source holds the joined path.
    pub fn identify_in(
        base: &Path,
        spec: &str,
        start: Option<Pose>,
    ) -> Result<TrackSource, TrackError> {
        let source = Self::identify_kind(base, spec)?;
        match source {
            TrackSource::RosMap {
                yaml,
                start: from_yaml,
            } => {
                let start = start
                    .or(from_yaml)
                    .ok_or_else(|| TrackError::NoStartPose { path: yaml.clone() })?;
                Ok(TrackSource::RosMap {
                    yaml,
                    start: Some(start),
                })
            }
            other if start.is_some() => Err(TrackError::StartNotApplicable {
                spec: spec.into(),
                kind: other.kind(),
            }),
            other => Ok(other),
        }
    }

    fn identify_kind(base: &Path, spec: &str) -> Result<TrackSource, TrackError> {
        let bare_word = !spec.is_empty()
            && !spec.contains(['/', '\\'])
            && Path::new(spec).extension().is_none()
            && spec != "."
            && spec != "..";
        let joined = base.join(spec);
        let path = joined.as_path();
        if bare_word && tracks_dir().join(spec).join("drivable_area.png").is_file() {
            return Ok(TrackSource::Shipped(spec.into()));
        }
        if !path.exists() {
            if bare_word || spec.is_empty() {
                // Most likely a mistyped name: say which names exist.
                return Err(TrackError::UnknownTrack {
                    name: spec.into(),
                    dir: tracks_dir(),
                    available: Track::names(),
                });
            }
            return Err(TrackError::NotFound { path: path.into() });
        }
        if path.is_dir() {
            return Ok(TrackSource::Folder(path.into()));
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("csv") => Ok(TrackSource::CentrelineCsv(path.into())),
            Some("yaml" | "yml") => yaml_source(path),
            _ => Err(TrackError::UnknownSource { path: path.into() }),
        }
    }

    /// The file or folder a user's source reads; `None` for a shipped track.
    pub fn path(&self) -> Option<&Path> {
        match self {
            TrackSource::Shipped(_) => None,
            TrackSource::Folder(p) | TrackSource::CentrelineCsv(p) => Some(p),
            TrackSource::RosMap { yaml, .. } => Some(yaml),
        }
    }

    /// A short word for the kind of source, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            TrackSource::Shipped(_) => "a shipped track",
            TrackSource::Folder(_) => "a racecar_gym track folder",
            TrackSource::RosMap { .. } => "a ROS map",
            TrackSource::CentrelineCsv(_) => "a centreline CSV",
        }
    }

    /// Loads the track.
    pub fn load(&self) -> Result<Track, TrackError> {
        match self {
            TrackSource::Shipped(name) => Track::load(name),
            TrackSource::Folder(dir) => Track::from_dir(dir),
            TrackSource::RosMap { yaml, start } => {
                let start = start.ok_or_else(|| TrackError::NoStartPose { path: yaml.clone() })?;
                Track::from_ros_map(yaml, start)
            }
            TrackSource::CentrelineCsv(csv) => Track::from_centreline_csv(csv, CSV_RESOLUTION_M),
        }
    }
}

/// A YAML file: a ROS map (`image:` key) or a racecar_gym track description (`map:` key, loaded
/// from its folder).
fn yaml_source(path: &Path) -> Result<TrackSource, TrackError> {
    let text = std::fs::read_to_string(path).map_err(|e| TrackError::io(path, e))?;
    let doc: Value = serde_yaml::from_str(&text).map_err(|e| TrackError::Yaml {
        path: path.into(),
        message: e.to_string(),
    })?;
    if doc.get("image").is_some() {
        let start = match doc.get("start_pose") {
            None | Some(Value::Null) => None,
            Some(v) => Some(pose_value(v).ok_or_else(|| TrackError::Yaml {
                path: path.into(),
                message: format!("key `start_pose`: expected [x, y, yaw] numbers, found {v:?}"),
            })?),
        };
        return Ok(TrackSource::RosMap {
            yaml: path.into(),
            start,
        });
    }
    if doc.get("map").is_some() {
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        return Ok(TrackSource::Folder(
            dir.map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        ));
    }
    Err(TrackError::Yaml {
        path: path.into(),
        message: "neither a ROS map_server map (no `image` key) nor a racecar_gym track \
                  (no `map` key)"
            .into(),
    })
}

fn pose_value(v: &Value) -> Option<Pose> {
    let seq = v.as_sequence()?;
    let n: Vec<f32> = seq
        .iter()
        .filter_map(Value::as_f64)
        .map(|x| x as f32)
        .collect();
    (seq.len() == 3 && n.len() == 3 && n.iter().all(|x| x.is_finite()))
        .then(|| Pose::new(n[0], n[1], n[2]))
}

/// Parses a `--start` value `X,Y,YAW` (metres, metres, radians).
pub fn parse_pose(text: &str) -> Result<Pose, TrackError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = |message: &str| TrackError::BadPose {
        text: text.into(),
        message: message.into(),
    };
    if fields.len() != 3 {
        return Err(bad("expected three numbers X,Y,YAW (m, m, rad)"));
    }
    let mut v = [0.0f32; 3];
    for (out, f) in v.iter_mut().zip(&fields) {
        *out = f
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(&format!("{f:?} is not a finite number")))?;
    }
    Ok(Pose::new(v[0], v[1], v[2]))
}

/// Resolves and loads a `--track` value with an optional `--start` pose: the one entry point the
/// command lines use (see the module docs).
pub fn resolve_track(spec: &str, start: Option<Pose>) -> Result<Track, TrackError> {
    TrackSource::identify(spec, start)?.load()
}
