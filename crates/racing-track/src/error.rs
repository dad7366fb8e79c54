//! Errors raised while loading or building a track.
//!
//! Every variant names the file it concerns, so that a user who points the simulator at their own
//! map sees at once which file is wrong and why.

use std::path::PathBuf;

/// Why a track could not be loaded or built.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A required file does not exist.
    #[error("{}: file not found", path.display())]
    NotFound {
        /// The missing file.
        path: PathBuf,
    },
    /// A shipped track name that has no directory.
    #[error("unknown track {name:?} in {}; available: {}", dir.display(), available.join(", "))]
    UnknownTrack {
        /// The requested name.
        name: String,
        /// The tracks directory searched.
        dir: PathBuf,
        /// The track names found there.
        available: Vec<String>,
    },
    /// Reading a file failed for a reason other than its absence.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image could not be decoded (bad PNG or PGM data, unsupported format).
    #[error("{}: bad image: {message}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An image has other dimensions than the map requires.
    #[error("{}: wrong image size {found_width}x{found_height}, expected {width}x{height}", path.display())]
    ImageSize {
        /// The image file.
        path: PathBuf,
        /// Expected width (px).
        width: usize,
        /// Expected height (px).
        height: usize,
        /// Width found (px).
        found_width: usize,
        /// Height found (px).
        found_height: usize,
    },
    /// A YAML file is not valid YAML, or a key is missing or has a bad value.
    #[error("{}: {message}", path.display())]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// What is wrong, naming the key where there is one.
        message: String,
    },
    /// A line of a CSV file could not be parsed.
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        message: String,
    },
    /// A line of a Wavefront OBJ wall mesh could not be parsed.
    #[error("{}: line {line}: {message}", path.display())]
    Obj {
        /// The OBJ file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        message: String,
    },
    /// A wall mesh whose horizontal section does not make walls around the track (open or
    /// branching outlines, no outline around the start, a start or the centreline outside it).
    #[error("{}: {message}", path.display())]
    MeshWalls {
        /// The OBJ file.
        path: PathBuf,
        /// What is wrong, with the place where there is one.
        message: String,
    },
    /// Too few points to form a closed track.
    #[error("{}: {found} points, a closed track needs at least 3", path.display())]
    TooFewPoints {
        /// The file.
        path: PathBuf,
        /// Points found.
        found: usize,
    },
    /// The start pose does not lie on the drivable area.
    #[error("{}: start ({x:.3}, {y:.3}) is not on the drivable area", path.display())]
    StartNotDrivable {
        /// The map file.
        path: PathBuf,
        /// Start x (m).
        x: f32,
        /// Start y (m).
        y: f32,
    },
    /// A parameter or value outside its valid range.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file the value belongs to.
        path: PathBuf,
        /// Which value, and why it is invalid.
        message: String,
    },
    /// The drivable area or centreline is not usable as a closed circuit.
    #[error("{}: {message}", path.display())]
    NotClosed {
        /// The map or centreline file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A ROS map was given without a start pose.
    #[error(
        "{}: a ROS map has no start line; pass --start X,Y,YAW (m, m, rad) or add \
         `start_pose: [x, y, yaw]` to the YAML",
        path.display()
    )]
    NoStartPose {
        /// The map's YAML file.
        path: PathBuf,
    },
    /// `--start` was given for a track source that defines its own start line.
    #[error(
        "--start applies only to ROS maps; {spec:?} is {kind}, which defines its own start line"
    )]
    StartNotApplicable {
        /// The `--track` value.
        spec: String,
        /// What kind of source it is.
        kind: &'static str,
    },
    /// A file that is not a known kind of track source.
    #[error(
        "{}: not a track source; expected a shipped track name, a racecar_gym track folder, \
         a ROS map .yaml or a centreline .csv",
        path.display()
    )]
    UnknownSource {
        /// The file.
        path: PathBuf,
    },
    /// A `--start` pose that does not parse.
    #[error("bad pose {text:?}: {message}")]
    BadPose {
        /// The text given.
        text: String,
        /// What is wrong with it.
        message: String,
    },
    /// A ring track ([`crate::Track::ring`]) with invalid dimensions.
    #[error("ring track: {message}")]
    BadRing {
        /// Which dimension, and why it is invalid.
        message: String,
    },
}

impl TrackError {
    /// Maps an I/O error on `path` to [`TrackError::NotFound`] or [`TrackError::Io`].
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        let path = path.into();
        if source.kind() == std::io::ErrorKind::NotFound {
            TrackError::NotFound { path }
        } else {
            TrackError::Io { path, source }
        }
    }
}
