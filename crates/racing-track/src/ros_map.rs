//! User tracks from F1TENTH/ROS `map_server` maps: a YAML file plus a PNG or binary PGM image.
//!
//! The YAML keys read are those of `map_server`: `image` (relative to the YAML file),
//! `resolution` (m/px), `origin: [x, y, yaw]` (the bottom-left corner; yaw must be 0),
//! `negate` (default 0), `occupied_thresh` (default 0.65) and `free_thresh` (default 0.196).
//! A pixel is drivable when it is *free* in `map_server`'s trinary sense:
//! occupancy `(255 - v) / 255` (or `v / 255` with `negate: 1`) below `free_thresh`; unknown and
//! occupied pixels are walls. Only the free region 4-connected to the start pose is kept, so the
//! room around a circuit does not count as track.

use std::path::Path;

use glam::Vec2;
use serde_yaml::Value;

use super::grid_map::GrayImage;
use super::{GridMap, Pose, Track, TrackError};

fn yaml_err(path: &Path, message: impl Into<String>) -> TrackError {
    TrackError::Yaml {
        path: path.into(),
        message: message.into(),
    }
}

/// A number under `key`, or `default` when the key is absent (`None` = required).
fn number(doc: &Value, path: &Path, key: &str, default: Option<f64>) -> Result<f64, TrackError> {
    match doc.get(key) {
        None | Some(Value::Null) => {
            default.ok_or_else(|| yaml_err(path, format!("missing key `{key}`")))
        }
        Some(Value::Bool(b)) => Ok(*b as u8 as f64),
        Some(v) => v
            .as_f64()
            .ok_or_else(|| yaml_err(path, format!("key `{key}`: expected a number, found {v:?}"))),
    }
}

impl Track {
    /// Loads a ROS `map_server` map (see the module docs for the keys read) with the start/finish
    /// line at `start`; the driving direction is `start.yaw`. The only grid start is `start`.
    ///
    /// Errors name the file: a missing or malformed YAML key, an unreadable image, a start off the
    /// free space, or free space that does not form a closed circuit through the start.
    pub fn from_ros_map(yaml_path: impl AsRef<Path>, start: Pose) -> Result<Track, TrackError> {
        let yaml_path = yaml_path.as_ref();
        let text = std::fs::read_to_string(yaml_path).map_err(|e| TrackError::io(yaml_path, e))?;
        let doc: Value =
            serde_yaml::from_str(&text).map_err(|e| yaml_err(yaml_path, e.to_string()))?;
        if !doc.is_mapping() {
            return Err(yaml_err(yaml_path, "expected a mapping of map_server keys"));
        }
        let image = match doc.get("image") {
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(yaml_err(
                    yaml_path,
                    format!("key `image`: expected a file name, found {v:?}"),
                ))
            }
            None => return Err(yaml_err(yaml_path, "missing key `image`")),
        };
        let resolution = number(&doc, yaml_path, "resolution", None)?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(yaml_err(
                yaml_path,
                format!("key `resolution`: must be > 0, got {resolution}"),
            ));
        }
        let origin: Vec<f64> = match doc.get("origin") {
            Some(Value::Sequence(s)) => s.iter().filter_map(Value::as_f64).collect(),
            _ => Vec::new(),
        };
        if origin.len() != 3 {
            return Err(yaml_err(
                yaml_path,
                "key `origin`: expected [x, y, yaw] numbers",
            ));
        }
        if origin[2].abs() > 1e-6 {
            return Err(yaml_err(
                yaml_path,
                format!(
                    "key `origin`: yaw {} is not supported (rotate the map image instead)",
                    origin[2]
                ),
            ));
        }
        let negate = number(&doc, yaml_path, "negate", Some(0.0))? != 0.0;
        let occupied = number(&doc, yaml_path, "occupied_thresh", Some(0.65))?;
        let free = number(&doc, yaml_path, "free_thresh", Some(0.196))?;
        if !(0.0..=1.0).contains(&free) || !(0.0..=1.0).contains(&occupied) || free > occupied {
            return Err(yaml_err(yaml_path, format!("free_thresh {free} / occupied_thresh {occupied}: need 0 <= free <= occupied <= 1")));
        }
        let image_path = yaml_path.parent().unwrap_or(Path::new(".")).join(&image);
        let img = GrayImage::read(&image_path)?;
        let origin = Vec2::new(origin[0] as f32, origin[1] as f32);
        let mut map = GridMap::new(img.width, img.height, resolution as f32, origin);
        let max = img.max as f64;
        for (d, &v) in map.data.iter_mut().zip(&img.data) {
            let p = v as f64 / max;
            let occ = if negate { p } else { 1.0 - p };
            *d = (occ < free) as u8;
        }
        let Some((row, col)) = map
            .world_to_pixel(start.position())
            .filter(|&(r, c)| map.data[r * map.width + c] != 0)
        else {
            return Err(TrackError::StartNotDrivable {
                path: image_path,
                x: start.x,
                y: start.y,
            });
        };
        map.keep_component(row, col);
        let name = yaml_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Track::from_grid(name, map, start, vec![start], &image_path, None)
    }
}
