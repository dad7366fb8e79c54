//! `.mcap` logs with Foxglove's JSON schemas, so an episode opens in Foxglove Studio.
//!
//! Channels (JSON messages, `jsonschema` schemas):
//! - `/scan` — `foxglove.LaserScan` in frame `lidar`;
//! - `/tf` — `foxglove.FrameTransform` `map → base_link` (the car) and `base_link → lidar`;
//! - `/action` — `{motor, steering}`; `/reward` — `{reward}`;
//! - `/progress` — `{lap_progress, speed, collision}`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use serde_json::json;

use super::EpisodeLog;
use crate::lidar::LidarParams;
use crate::SimError;

/// Topic names used in the log.
#[derive(Clone, Copy, Debug)]
pub struct McapChannels;

impl McapChannels {
    /// LiDAR scans.
    pub const SCAN: &'static str = "/scan";
    /// Car pose and sensor frame.
    pub const TF: &'static str = "/tf";
    /// Actions.
    pub const ACTION: &'static str = "/action";
    /// Rewards.
    pub const REWARD: &'static str = "/reward";
    /// Progress, speed, collisions.
    pub const PROGRESS: &'static str = "/progress";
}

const VEC3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
const TIME: &str =
    r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#;

fn laser_scan_schema() -> String {
    format!(
        r#"{{"title":"foxglove.LaserScan","type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"pose":{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}}}},"start_angle":{{"type":"number"}},"end_angle":{{"type":"number"}},"ranges":{{"type":"array","items":{{"type":"number"}}}},"intensities":{{"type":"array","items":{{"type":"number"}}}}}}}}"#
    )
}

fn frame_transform_schema() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransform","type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}}}}"#
    )
}

fn object_schema(title: &str, fields: &[(&str, &str)]) -> String {
    let props: Vec<String> = fields
        .iter()
        .map(|(name, ty)| format!(r#""{name}":{{"type":"{ty}"}}"#))
        .collect();
    format!(
        r#"{{"title":"{title}","type":"object","properties":{{{}}}}}"#,
        props.join(",")
    )
}

fn stamp(time: f32) -> serde_json::Value {
    let ns = (time as f64 * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn yaw_quat(yaw: f32) -> serde_json::Value {
    let half = 0.5 * yaw as f64;
    json!({"x": 0.0, "y": 0.0, "z": half.sin(), "w": half.cos()})
}

/// Writes `log` to `path` as an `.mcap` file (written to a temporary name, then renamed).
///
/// `lidar_offset` is the sensor's distance ahead of the car's reference point (m).
pub fn write_mcap(
    path: &Path,
    log: &EpisodeLog,
    lidar: &LidarParams,
    lidar_offset: f32,
) -> Result<(), SimError> {
    let err = |e: &dyn std::fmt::Display| SimError::Record {
        path: path.to_path_buf(),
        why: e.to_string(),
    };
    let tmp = path.with_extension("mcap.tmp");
    let file = File::create(&tmp).map_err(|e| err(&e))?;
    let mut w = mcap::WriteOptions::new()
        .profile("")
        .library("racing-sim")
        .create(BufWriter::new(file))
        .map_err(|e| err(&e))?;
    let none = BTreeMap::new();
    let channel = |w: &mut mcap::Writer<BufWriter<File>>, name: &str, schema: &str, topic: &str| {
        let sid = w
            .add_schema(name, "jsonschema", schema.as_bytes())
            .map_err(|e| err(&e))?;
        w.add_channel(sid, topic, "json", &none)
            .map_err(|e| err(&e))
    };
    let scan_ch = channel(
        &mut w,
        "foxglove.LaserScan",
        &laser_scan_schema(),
        McapChannels::SCAN,
    )?;
    let tf_ch = channel(
        &mut w,
        "foxglove.FrameTransform",
        &frame_transform_schema(),
        McapChannels::TF,
    )?;
    let action_ch = channel(
        &mut w,
        "racing.Action",
        &object_schema(
            "racing.Action",
            &[("motor", "number"), ("steering", "number")],
        ),
        McapChannels::ACTION,
    )?;
    let reward_ch = channel(
        &mut w,
        "racing.Reward",
        &object_schema("racing.Reward", &[("reward", "number")]),
        McapChannels::REWARD,
    )?;
    let progress_ch = channel(
        &mut w,
        "racing.Progress",
        &object_schema(
            "racing.Progress",
            &[
                ("lap_progress", "number"),
                ("speed", "number"),
                ("collision", "boolean"),
            ],
        ),
        McapChannels::PROGRESS,
    )?;

    let mut sequence = 0u32;
    let mut write =
        |w: &mut mcap::Writer<BufWriter<File>>, ch: u16, time: f32, msg: serde_json::Value| {
            let t = (time as f64 * 1e9).round() as u64;
            sequence += 1;
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, msg.to_string().as_bytes())
                .map_err(|e| err(&e))
        };
    for f in &log.frames {
        write(
            &mut w,
            tf_ch,
            f.time,
            json!({
                "timestamp": stamp(f.time), "parent_frame_id": "map", "child_frame_id": "base_link",
                "translation": {"x": f.pose.x, "y": f.pose.y, "z": 0.0}, "rotation": yaw_quat(f.pose.yaw),
            }),
        )?;
        write(
            &mut w,
            tf_ch,
            f.time,
            json!({
                "timestamp": stamp(f.time), "parent_frame_id": "base_link", "child_frame_id": "lidar",
                "translation": {"x": lidar_offset, "y": 0.0, "z": 0.0}, "rotation": yaw_quat(0.0),
            }),
        )?;
        write(
            &mut w,
            scan_ch,
            f.time,
            json!({
                "timestamp": stamp(f.time), "frame_id": "lidar",
                "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": yaw_quat(0.0)},
                "start_angle": lidar.angle_min(),
                "end_angle": lidar.angle_min() + lidar.angle_increment() * (lidar.n_rays - 1) as f32,
                "ranges": f.scan, "intensities": [],
            }),
        )?;
        write(
            &mut w,
            action_ch,
            f.time,
            json!({"motor": f.action[0], "steering": f.action[1]}),
        )?;
        write(&mut w, reward_ch, f.time, json!({"reward": f.reward}))?;
        write(
            &mut w,
            progress_ch,
            f.time,
            json!({
                "lap_progress": f.lap_progress, "speed": f.speed, "collision": f.collision,
            }),
        )?;
    }
    w.finish().map_err(|e| err(&e))?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(|e| err(&e))
}
