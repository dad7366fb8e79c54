//! `cargo xtask encode`: the three LiDAR encodings of one
//! scan, as in the paper's Figures 2–3.
//!
//! Writes `scan.png` (range against ray angle), `lidar.png` (hit points around the car),
//! `occupancy.png` (the 10 m x 10 m drivable-area crop), `polar_bar_chart.png` and
//! `figure.png` with the four side by side.

use std::path::PathBuf;

use anyhow::{bail, Context};
use lidar_encode::{
    LidarImage, LidarImageParams, MapView, OccupancyGrid, OccupancyParams, PolarBarChart,
    PolarBarChartParams, ScanGeometry,
};
use racing_sim::lidar::{CastScratch, LidarParams, SegmentCaster};
use racing_sim::track::WallSource;

use crate::cli::TrackFlags;
use crate::image::{upscale, write_gray, write_rgb};

const PANEL: usize = 256;

/// The flags of `cargo xtask encode`.
#[derive(clap::Args, Debug)]
pub struct EncodeFlags {
    #[command(flatten)]
    track: TrackFlags,
    /// The car's pose (metres, metres, radians), on the drivable area.
    #[arg(long, value_name = "X,Y,YAW", default_value = "6,0,0")]
    pose: String,
    /// The output directory.
    #[arg(long, value_name = "DIR", default_value = "runs/encode")]
    out: PathBuf,
}

/// Writes the three encodings of the scan at `--pose` as PNGs.
pub fn run(flags: &EncodeFlags) -> anyhow::Result<()> {
    let track = flags.track.load()?;
    let name = track.name.as_str();
    let pose_text = flags.pose.as_str();
    let pose: Vec<f32> = pose_text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--pose {pose_text}: expected X,Y,YAW in metres and radians"))?;
    let [x, y, yaw] = pose[..] else {
        bail!("--pose {pose_text}: expected three numbers X,Y,YAW");
    };
    let out = &flags.out;
    std::fs::create_dir_all(out)?;

    if !track.drivable.is_drivable(glam_vec(x, y)) {
        bail!("pose ({x}, {y}) is not on the drivable area of {name}");
    }
    let lidar = LidarParams::default();
    let caster = SegmentCaster::for_track(lidar.clone(), &track, WallSource::Mesh);
    let mut scan = vec![0.0; lidar.n_rays];
    caster.scan(glam_vec(x, y), yaw, &mut scan, &mut CastScratch::default());
    let geometry =
        ScanGeometry::from_fov(lidar.n_rays, lidar.fov, lidar.range_min, lidar.range_max);

    let scan_plot = plot_scan(&scan, lidar.range_max);
    let points = LidarImage::new(
        geometry,
        LidarImageParams {
            size: PANEL,
            extent: 20.0,
            draw_max_range: false,
        },
    )?;
    let mut lidar_img = vec![0u8; points.frame_len()];
    points.encode(&scan, &mut lidar_img)?;

    let map = MapView::new(
        &track.drivable.data,
        track.drivable.width,
        track.drivable.height,
        track.drivable.resolution,
        (track.drivable.origin.x, track.drivable.origin.y),
    )?;
    let occupancy = OccupancyGrid::new(OccupancyParams::default())?;
    let mut occ = vec![0u8; occupancy.frame_len()];
    occupancy.encode(&map, lidar_encode::Pose::new(x, y, yaw), &mut occ)?;
    let occ_side = occupancy.params().size;
    let occ = upscale(&occ, occ_side, occ_side, PANEL / occ_side);

    let chart = PolarBarChart::new(geometry, PolarBarChartParams::agent())?;
    let mut bars = vec![0u8; chart.frame_len()];
    chart.encode(&scan, &mut bars)?;
    let side = chart.params().width;
    let bars = upscale(&bars, side, chart.params().height, PANEL / side);

    write_gray(&out.join("scan.png"), PANEL, PANEL, &scan_plot)?;
    write_gray(&out.join("lidar.png"), PANEL, PANEL, &lidar_img)?;
    write_gray(&out.join("occupancy.png"), PANEL, PANEL, &occ)?;
    write_gray(&out.join("polar_bar_chart.png"), PANEL, PANEL, &bars)?;

    // Side by side, with a thin separator, as one RGB figure.
    let panels = [&scan_plot, &lidar_img, &occ, &bars];
    let gap = 8;
    let width = panels.len() * PANEL + (panels.len() - 1) * gap;
    let mut figure = vec![255u8; width * PANEL * 3];
    for (k, panel) in panels.iter().enumerate() {
        for row in 0..PANEL {
            for col in 0..PANEL {
                let v = panel[row * PANEL + col];
                let i = 3 * (row * width + k * (PANEL + gap) + col);
                figure[i..i + 3].copy_from_slice(&[v, v, v]);
            }
        }
    }
    write_rgb(&out.join("figure.png"), width, PANEL, &figure)?;
    println!(
        "{name} at ({x}, {y}, {yaw}): wrote scan, lidar, occupancy, polar_bar_chart and figure PNGs to {}",
        out.display()
    );
    Ok(())
}

fn glam_vec(x: f32, y: f32) -> racing_sim::glam::Vec2 {
    racing_sim::glam::Vec2::new(x, y)
}

/// Range against ray angle: the raw scan, left of the car on the left as in the polar chart.
fn plot_scan(scan: &[f32], range_max: f32) -> Vec<u8> {
    let mut img = vec![0u8; PANEL * PANEL];
    let n = scan.len();
    for col in 0..PANEL {
        // Column 0 is the left end of the field of view, i.e. the last ray in ROS order.
        let i = n - 1 - (col * (n - 1)) / (PANEL - 1);
        let r = (scan[i] / range_max).clamp(0.0, 1.0);
        let row = ((1.0 - r) * (PANEL - 1) as f32).round() as usize;
        for dr in 0..2 {
            if row + dr < PANEL {
                img[(row + dr) * PANEL + col] = 255;
            }
        }
    }
    img
}
