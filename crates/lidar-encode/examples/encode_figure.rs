//! Writes the three encodings of one pose as PNGs, next to the raw scan, like the paper's
//! Figures 2 and 3.
//!
//! ```text
//! cargo run --release -p lidar-encode --example encode_figure -- \
//!     [--map drivable.pgm --resolution 0.05 --origin -50,-50] [--pose x,y,yaw] [--out DIR]
//! ```
//!
//! The map is a binary PGM (P5, 8-bit, row 0 = top, value > 0 = drivable); without `--map` a
//! built-in oval track is used. The scan is ray-cast on the map from the pose with the F1TENTH
//! geometry. Written to `DIR` (default `encode-figure`): `scan.png` (the raw scan, 256 px,
//! 30 m x 30 m), `lidar.png`, `occupancy.png`, `polar_bar_chart.png` (64 x 64 each) and
//! `figure.png` with all four side by side, each 64 px image scaled 4x.

use std::fs;
use std::path::{Path, PathBuf};

use lidar_encode::{
    LidarImage, LidarImageParams, MapView, OccupancyGrid, OccupancyParams, PolarBarChart,
    PolarBarChartParams, Pose, ScanGeometry,
};

type Error = Box<dyn std::error::Error>;

struct Args {
    map: Option<PathBuf>,
    resolution: f32,
    origin: (f32, f32),
    pose: Option<Pose>,
    out: PathBuf,
}

fn floats(s: &str, n: usize) -> Result<Vec<f32>, Error> {
    let v = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<Vec<_>, _>>()?;
    if v.len() == n {
        Ok(v)
    } else {
        Err(format!("expected {n} comma-separated numbers, got `{s}`").into())
    }
}

fn parse_args() -> Result<Args, Error> {
    let mut args = Args {
        map: None,
        resolution: 0.05,
        origin: (-50.0, -50.0),
        pose: None,
        out: PathBuf::from("encode-figure"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--map" => args.map = Some(PathBuf::from(value)),
            "--resolution" => args.resolution = value.parse()?,
            "--origin" => {
                let v = floats(&value, 2)?;
                args.origin = (v[0], v[1]);
            }
            "--pose" => {
                let v = floats(&value, 3)?;
                args.pose = Some(Pose::new(v[0], v[1], v[2]));
            }
            "--out" => args.out = PathBuf::from(value),
            other => return Err(format!("unknown flag {other}").into()),
        }
    }
    Ok(args)
}

/// Reads a binary 8-bit PGM: `(width, height, pixels)`.
fn read_pgm(path: &Path) -> Result<(usize, usize, Vec<u8>), Error> {
    let bytes = fs::read(path)?;
    // Header: magic, width, height, maxval, separated by whitespace (comments not supported).
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("truncated PGM header".into());
        }
        fields.push(std::str::from_utf8(&bytes[start..pos])?.to_owned());
    }
    if fields[0] != "P5" || fields[3] != "255" {
        return Err("only 8-bit binary PGM (P5, maxval 255) is supported".into());
    }
    let (w, h): (usize, usize) = (fields[1].parse()?, fields[2].parse()?);
    let data = bytes
        .get(pos + 1..pos + 1 + w * h)
        .ok_or("truncated PGM data")?;
    Ok((w, h, data.to_vec()))
}

/// An oval track 60 m x 40 m, 3 m wide, in a 1400 x 1000 px map of 0.05 m around the origin.
fn oval_track() -> (usize, usize, Vec<u8>, f32, (f32, f32), Pose) {
    let (w, h, res) = (1400, 1000, 0.05f32);
    let origin = (-35.0, -25.0);
    let mut data = vec![0u8; w * h];
    for row in 0..h {
        for col in 0..w {
            let x = origin.0 + (col as f32 + 0.5) * res;
            let y = origin.1 + (h as f32 - row as f32 - 0.5) * res;
            // Distance to a stadium-shaped centre line: straights at y = ±15 from x = -15 to 15.
            let dx = (x.abs() - 15.0).max(0.0);
            let d = ((dx * dx + y * y).sqrt() - 15.0).abs();
            data[row * w + col] = if d < 1.5 { 255 } else { 0 };
        }
    }
    (w, h, data, res, origin, Pose::new(10.0, -15.0, 0.0))
}

/// Casts every ray of `geometry` from `pose` until it leaves the drivable area.
fn ray_cast(map: &MapView<'_>, geometry: &ScanGeometry, pose: Pose) -> Vec<f32> {
    let step = 0.5 * map.resolution();
    (0..geometry.n_rays)
        .map(|i| {
            let (s, c) = (pose.yaw + geometry.ray_angle(i)).sin_cos();
            let mut t = geometry.range_min;
            while t < geometry.range_max {
                let hit = match map.pixel_at(pose.x + t * c, pose.y + t * s) {
                    Some((row, col)) => map.data()[row * map.width() + col] == 0,
                    None => true,
                };
                if hit {
                    return t;
                }
                t += step;
            }
            f32::INFINITY
        })
        .collect()
}

/// Scales a `size x size` image by `k` (nearest neighbour).
fn upscale(img: &[u8], size: usize, k: usize) -> Vec<u8> {
    let n = size * k;
    (0..n * n)
        .map(|i| img[(i / n / k) * size + (i % n) / k])
        .collect()
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Writes an 8-bit greyscale PNG, stored without compression (zlib "stored" blocks).
fn write_png(path: &Path, width: usize, height: usize, pixels: &[u8]) -> Result<(), Error> {
    let mut raw = Vec::with_capacity((width + 1) * height);
    for line in pixels.chunks(width) {
        raw.push(0); // Filter type: none.
        raw.extend_from_slice(line);
    }
    let mut zlib = vec![0x78, 0x01];
    let mut blocks = raw.chunks(65_535).peekable();
    while let Some(block) = blocks.next() {
        zlib.push(u8::from(blocks.peek().is_none()));
        let len = block.len() as u16;
        zlib.extend_from_slice(&len.to_le_bytes());
        zlib.extend_from_slice(&(!len).to_le_bytes());
        zlib.extend_from_slice(block);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &byte in &raw {
        a = (a + u32::from(byte)) % 65_521;
        b = (b + a) % 65_521;
    }
    zlib.extend_from_slice(&((b << 16) | a).to_be_bytes());

    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        png.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = png.len();
        png.extend_from_slice(kind);
        png.extend_from_slice(data);
        let crc = crc32(&png[start..]);
        png.extend_from_slice(&crc.to_be_bytes());
    };
    let mut header = Vec::new();
    header.extend_from_slice(&(width as u32).to_be_bytes());
    header.extend_from_slice(&(height as u32).to_be_bytes());
    header.extend_from_slice(&[8, 0, 0, 0, 0]); // 8-bit greyscale, no interlace.
    chunk(b"IHDR", &header);
    chunk(b"IDAT", &zlib);
    chunk(b"IEND", &[]);
    fs::write(path, png)?;
    Ok(())
}

fn main() -> Result<(), Error> {
    let args = parse_args()?;
    let (w, h, data, res, origin, default_pose) = match &args.map {
        Some(path) => {
            let (w, h, data) = read_pgm(path)?;
            (
                w,
                h,
                data,
                args.resolution,
                args.origin,
                Pose::new(0.0, 0.0, 0.0),
            )
        }
        None => oval_track(),
    };
    let pose = args.pose.unwrap_or(default_pose);
    let map = MapView::new(&data, w, h, res, origin)?;
    let geometry = ScanGeometry::default();
    let scan = ray_cast(&map, &geometry, pose);

    // The raw scan at high resolution, with the car as a grey dot.
    let scan_params = LidarImageParams {
        size: 256,
        ..LidarImageParams::default()
    };
    let mut scan_img = vec![0u8; 256 * 256];
    LidarImage::new(geometry, scan_params)?.encode(&scan, &mut scan_img)?;
    for (r, c) in [(127, 127), (127, 128), (128, 127), (128, 128)] {
        scan_img[r * 256 + c] = 128;
    }

    let mut lidar = vec![0u8; 64 * 64];
    LidarImage::new(geometry, LidarImageParams::default())?.encode(&scan, &mut lidar)?;
    let mut occupancy = vec![0u8; 64 * 64];
    OccupancyGrid::new(OccupancyParams::default())?.encode(&map, pose, &mut occupancy)?;
    let mut chart = vec![0u8; 64 * 64];
    let stats =
        PolarBarChart::new(geometry, PolarBarChartParams::agent())?.encode(&scan, &mut chart)?;

    fs::create_dir_all(&args.out)?;
    write_png(&args.out.join("scan.png"), 256, 256, &scan_img)?;
    write_png(&args.out.join("lidar.png"), 64, 64, &lidar)?;
    write_png(&args.out.join("occupancy.png"), 64, 64, &occupancy)?;
    write_png(&args.out.join("polar_bar_chart.png"), 64, 64, &chart)?;

    // Side by side on a grey background, 8 px apart.
    let panels = [
        scan_img,
        upscale(&lidar, 64, 4),
        upscale(&occupancy, 64, 4),
        upscale(&chart, 64, 4),
    ];
    let (gap, side) = (8, 256);
    let fig_w = gap + panels.len() * (side + gap);
    let fig_h = side + 2 * gap;
    let mut figure = vec![160u8; fig_w * fig_h];
    for (k, panel) in panels.iter().enumerate() {
        let x0 = gap + k * (side + gap);
        for r in 0..side {
            let dst = (gap + r) * fig_w + x0;
            figure[dst..dst + side].copy_from_slice(&panel[r * side..(r + 1) * side]);
        }
    }
    write_png(&args.out.join("figure.png"), fig_w, fig_h, &figure)?;
    println!(
        "pose ({}, {}, {}): {} of {} rays without a return; wrote {}",
        pose.x,
        pose.y,
        pose.yaw,
        stats.n_no_return,
        geometry.n_rays,
        args.out.display()
    );
    Ok(())
}
