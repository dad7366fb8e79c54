//! Scans at the same poses: racecar_gym's recorded ones against this simulator's LiDAR.
//!
//! `experiments/fidelity/probe_scans.py` teleports racecar_gym's car to poses on a track and
//! records its noise-free scans with the laser link's world pose (`<name>.json`, the ranges in
//! millimetres in `<name>.u16`). [`compare_scans`] casts this simulator's LiDAR from each laser
//! pose against a track's walls and reports how far the ranges are apart.

use std::path::Path;

use glam::Vec2;
use serde::Deserialize;

use crate::lidar::{CastScratch, LidarParams, ScanLayout, SegmentCaster};
use crate::track::{Track, WallSource};
use crate::SimError;

/// Recorded scans with the pose each was taken from.
#[derive(Clone, Debug)]
pub struct RecordedScans {
    /// The track the scans were taken on.
    pub track: String,
    /// Laser pose per scan: world x, y (m) and yaw (rad).
    pub poses: Vec<[f32; 3]>,
    /// Ranges (m), one row of `rays` per pose.
    pub ranges: Vec<Vec<f32>>,
    /// racecar_gym's LiDAR settings: `angle_start`, `angle`, `min_range`, `range`.
    pub angle_start: f32,
    /// Field of view (rad).
    pub angle: f32,
    /// Minimum range (m).
    pub min_range: f32,
    /// Maximum range (m).
    pub range: f32,
}

#[derive(Deserialize)]
struct ScanMeta {
    track: String,
    rays: usize,
    angle_start: f32,
    angle: f32,
    min_range: f32,
    range: f32,
    poses: Vec<Vec<f32>>,
}

impl RecordedScans {
    /// Reads `<stem>.json` and `<stem>.u16`.
    ///
    /// # Errors
    /// [`SimError::Data`] naming the file that is missing, malformed or of the wrong size.
    pub fn load(stem: &Path) -> Result<Self, SimError> {
        let json = stem.with_extension("json");
        let raw = stem.with_extension("u16");
        let bad = |path: &Path, why: String| SimError::Data {
            path: path.into(),
            why,
        };
        let text = std::fs::read_to_string(&json).map_err(|e| bad(&json, e.to_string()))?;
        let meta: ScanMeta = serde_json::from_str(&text).map_err(|e| bad(&json, e.to_string()))?;
        let bytes = std::fs::read(&raw).map_err(|e| bad(&raw, e.to_string()))?;
        let expected = meta.poses.len() * meta.rays * 2;
        if bytes.len() != expected || meta.rays == 0 {
            return Err(bad(
                &raw,
                format!(
                    "{} bytes, expected {expected} ({} poses x {} rays x 2)",
                    bytes.len(),
                    meta.poses.len(),
                    meta.rays
                ),
            ));
        }
        let mut poses = Vec::with_capacity(meta.poses.len());
        for (i, p) in meta.poses.iter().enumerate() {
            if p.len() < 3 || p.iter().any(|v| !v.is_finite()) {
                return Err(bad(&json, format!("pose {i} is not x, y, yaw: {p:?}")));
            }
            poses.push([p[0], p[1], p[2]]);
        }
        let ranges = bytes
            .chunks_exact(meta.rays * 2)
            .map(|row| {
                row.chunks_exact(2)
                    .map(|b| f32::from(u16::from_le_bytes([b[0], b[1]])) / 1000.0)
                    .collect()
            })
            .collect();
        Ok(Self {
            track: meta.track,
            poses,
            ranges,
            angle_start: meta.angle_start,
            angle: meta.angle,
            min_range: meta.min_range,
            range: meta.range,
        })
    }

    /// This simulator's LiDAR set up as racecar_gym's (its layout, no noise).
    pub fn lidar(&self) -> LidarParams {
        LidarParams {
            n_rays: self.ranges[0].len(),
            fov: self.angle,
            angle_start: self.angle_start,
            range_min: self.min_range,
            range_max: self.range,
            noise: 0.0,
            ..LidarParams::racecar_gym()
        }
    }
}

/// Per-ray differences between recorded and simulated scans.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanComparison {
    /// Rays compared.
    pub rays: usize,
    /// Median of |recorded − simulated| (m).
    pub median: f32,
    /// 95th percentile (m).
    pub p95: f32,
    /// Fraction of rays within 2 cm.
    pub within_2cm: f32,
    /// Median of the per-pose signed mean difference (simulated − recorded, m): a wall offset
    /// shows here.
    pub median_bias: f32,
    /// Of the rays more than 2 cm apart, the fraction cast from a pose whose laser is within
    /// `range_min` of a wall (where racecar_gym's rays start beyond the wall).
    pub tail_near_wall: f32,
}

/// Casts `lidar` from every recorded pose against `track`'s `walls` and compares. A scan in the ROS
/// layout is reversed first (racecar_gym's rays run from the left), so that the old simulator's
/// scans can be compared too, up to their 0.6° different ray angles.
pub fn compare_scans(
    recorded: &RecordedScans,
    track: &Track,
    walls: WallSource,
    lidar: LidarParams,
) -> ScanComparison {
    let caster = if lidar.layout == ScanLayout::RacecarGym {
        // The recorded poses include lasers poking through a wall, whose near wall faces away:
        // the culled caster's own near-wall fallback never sees it. PyBullet's triangles are
        // solid from behind, so no back face may be culled.
        SegmentCaster::new(lidar.clone(), track.walls_for(walls), None)
    } else {
        SegmentCaster::for_track(lidar.clone(), track, walls)
    };
    let mut scratch = CastScratch::default();
    let mut scan = vec![0.0; lidar.n_rays];
    let mut diffs = Vec::new();
    let mut biases = Vec::new();
    let (mut tail, mut tail_near) = (0usize, 0usize);
    for (pose, theirs) in recorded.poses.iter().zip(&recorded.ranges) {
        let near = track.wall_distance(Vec2::new(pose[0], pose[1])) < lidar.range_min;
        caster.scan(
            Vec2::new(pose[0], pose[1]),
            pose[2],
            &mut scan,
            &mut scratch,
        );
        if lidar.layout == ScanLayout::Ros {
            scan.reverse();
        }
        let mut sum = 0.0;
        for (ours, theirs) in scan.iter().zip(theirs) {
            let ours = ours.clamp(lidar.range_min, lidar.range_max);
            let d = (ours - theirs).abs();
            if d > 0.02 {
                tail += 1;
                tail_near += usize::from(near);
            }
            diffs.push(d);
            sum += ours - theirs;
        }
        biases.push(sum / scan.len() as f32);
    }
    let quantile = |v: &mut Vec<f32>, q: f32| {
        v.sort_by(f32::total_cmp);
        v[((v.len() - 1) as f32 * q).round() as usize]
    };
    let within = diffs.iter().filter(|d| **d <= 0.02).count() as f32 / diffs.len() as f32;
    ScanComparison {
        rays: diffs.len(),
        median: quantile(&mut diffs, 0.5),
        p95: quantile(&mut diffs, 0.95),
        within_2cm: within,
        median_bias: quantile(&mut biases, 0.5),
        tail_near_wall: tail_near as f32 / tail.max(1) as f32,
    }
}
