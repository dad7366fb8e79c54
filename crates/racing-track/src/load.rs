//! Loading the shipped racecar_gym tracks from `tracks/<name>/`.
//!
//! A track directory holds:
//! - `<name>.yml` (or the directory's only YAML file): racecar_gym's track description; only `map.resolution` and `map.origin` are
//!   read (its `maps`/`starting_grid` entries name racecar_gym's npz files, which are not shipped);
//!   an optional `start_line: [x, y, yaw]` key moves the start/finish line, which is otherwise at
//!   world (0, 0) facing +x as in all racecar_gym maps;
//! - `drivable_area.png`: the drivable raster, white = drivable, row 0 at the top;
//! - `starts.csv`: the grid start poses `x_m,y_m,yaw_rad`, pole first (racecar_gym's
//!   `starts.npz` converted to text); `#` lines are comments; every pose must be drivable;
//! - `progress_u16.png`: racecar_gym's progress map (not read by the loader; kept for comparison);
//! - `walls.obj` (optional): racecar_gym's wall mesh `meshes/Walls.obj`, unchanged; the walls are
//!   its horizontal section (see [`Track::walls`]). A racecar_gym package folder with the mesh
//!   still at `meshes/Walls.obj` is read the same way. Without either the walls are the contour of
//!   `drivable_area.png`.

use std::path::{Path, PathBuf};

use glam::Vec2;
use serde::Deserialize;

use super::grid_map::GrayImage;
use super::{GridMap, Pose, Track, TrackError};

/// The directory holding the shipped tracks: `$RACING_SIM_TRACKS` if set, else the repository's
/// `tracks/`.
pub fn tracks_dir() -> PathBuf {
    match std::env::var_os("RACING_SIM_TRACKS") {
        Some(dir) => PathBuf::from(dir),
        None => PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tracks")),
    }
}

#[derive(Deserialize)]
struct TrackYaml {
    map: MapYaml,
    #[serde(default)]
    start_line: Option<[f32; 3]>,
}

#[derive(Deserialize)]
struct MapYaml {
    resolution: f32,
    origin: Vec<f32>,
}

impl Track {
    /// Loads the shipped track `name` from [`tracks_dir`]`/<name>/`.
    pub fn load(name: &str) -> Result<Track, TrackError> {
        let dir = tracks_dir();
        let path = dir.join(name);
        if name.is_empty() || name.contains(['/', '\\']) || !path.is_dir() {
            return Err(TrackError::UnknownTrack {
                name: name.into(),
                available: names_in(&dir),
                dir,
            });
        }
        Track::from_dir(&path)
    }

    /// Names of the shipped tracks (directories of [`tracks_dir`] with a `drivable_area.png`), sorted.
    pub fn names() -> Vec<String> {
        names_in(&tracks_dir())
    }

    /// Loads a track directory in the racecar_gym layout described in this module's docs.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Track, TrackError> {
        let dir = dir.as_ref();
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "track".into());
        let yaml_path = track_yaml(dir, &name);
        let text =
            std::fs::read_to_string(&yaml_path).map_err(|e| TrackError::io(&yaml_path, e))?;
        let yaml: TrackYaml = serde_yaml::from_str(&text).map_err(|e| TrackError::Yaml {
            path: yaml_path.clone(),
            message: e.to_string(),
        })?;
        let resolution = yaml.map.resolution;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(TrackError::Yaml {
                path: yaml_path,
                message: format!("map.resolution: must be > 0, got {resolution}"),
            });
        }
        if yaml.map.origin.len() < 2 {
            return Err(TrackError::Yaml {
                path: yaml_path,
                message: "map.origin: expected [x, y, yaw]".into(),
            });
        }
        let origin = Vec2::new(yaml.map.origin[0], yaml.map.origin[1]);
        let png_path = dir.join("drivable_area.png");
        let image = GrayImage::read(&png_path)?;
        let mut map = GridMap::new(image.width, image.height, resolution, origin);
        let half = image.max / 2;
        for (d, &v) in map.data.iter_mut().zip(&image.data) {
            *d = (v > half) as u8;
        }
        // The progress map is not used, but one of another size than the drivable area means the
        // directory mixes files of different maps. Only the header is read, which is cheap.
        let progress_path = dir.join("progress_u16.png");
        if progress_path.is_file() {
            let (w, h) = GrayImage::png_size(&progress_path)?;
            if (w, h) != (image.width, image.height) {
                return Err(TrackError::ImageSize {
                    path: progress_path,
                    width: image.width,
                    height: image.height,
                    found_width: w,
                    found_height: h,
                });
            }
        }
        let starts_path = dir.join("starts.csv");
        let grid_starts = read_starts(&starts_path)?;
        let start = match yaml.start_line {
            Some([x, y, yaw]) => Pose { x, y, yaw },
            None => Pose::default(),
        };
        // A grid start in a wall would end every episode at once; refuse such a file.
        if let Some(bad) = grid_starts.iter().find(|p| !map.is_drivable(p.position())) {
            return Err(TrackError::StartNotDrivable {
                path: starts_path,
                x: bad.x,
                y: bad.y,
            });
        }
        let mesh = wall_mesh(dir);
        Track::from_grid(name, map, start, grid_starts, &png_path, mesh.as_deref())
    }
}

/// The folder's wall mesh: `walls.obj` (the shipped layout), else `meshes/Walls.obj` (a
/// racecar_gym track package as unzipped), else none.
fn wall_mesh(dir: &Path) -> Option<PathBuf> {
    [dir.join("walls.obj"), dir.join("meshes").join("Walls.obj")]
        .into_iter()
        .find(|p| p.is_file())
}

/// `<name>.yml`, or else the directory's only `.yml`/`.yaml` file (so a copied and renamed track
/// directory still loads); the expected path when neither exists, for the error.
fn track_yaml(dir: &Path, name: &str) -> PathBuf {
    let expected = dir.join(format!("{name}.yml"));
    if expected.is_file() {
        return expected;
    }
    let yamls: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "yml" || e == "yaml"))
        .collect();
    match yamls.as_slice() {
        [only] => only.clone(),
        _ => expected,
    }
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join("drivable_area.png").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Parses a small CSV of numbers: one record of `n` fields per non-comment, non-empty line,
/// returned with its 1-based line number.
pub(crate) fn read_number_rows(
    path: &Path,
    n: usize,
    what: &str,
) -> Result<Vec<(usize, Vec<f32>)>, TrackError> {
    let text = std::fs::read_to_string(path).map_err(|e| TrackError::io(path, e))?;
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |message: String| TrackError::Csv {
            path: path.into(),
            line: k + 1,
            message,
        };
        if fields.len() != n {
            return Err(bad(format!(
                "expected {n} fields ({what}), found {}",
                fields.len()
            )));
        }
        let mut row = Vec::with_capacity(n);
        for f in fields {
            match f.parse::<f32>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => return Err(bad(format!("{f:?} is not a finite number"))),
            }
        }
        rows.push((k + 1, row));
    }
    Ok(rows)
}

fn read_starts(path: &Path) -> Result<Vec<Pose>, TrackError> {
    let rows = read_number_rows(path, 3, "x_m,y_m,yaw_rad")?;
    if rows.is_empty() {
        return Err(TrackError::Csv {
            path: path.into(),
            line: 1,
            message: "no start poses (expected lines x_m,y_m,yaw_rad)".into(),
        });
    }
    Ok(rows
        .iter()
        .map(|(_, r)| Pose {
            x: r[0],
            y: r[1],
            yaw: r[2],
        })
        .collect())
}
