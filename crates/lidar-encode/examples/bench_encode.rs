//! Throughput of every encoding at 64 x 64, single-threaded and batch-parallel.
//!
//! ```text
//! cargo run --release -p lidar-encode --example bench_encode [-- --json] [--frames N] [--runs R]
//! ```
//!
//! Scans are synthetic (random poses in a circular room, 1% no-returns) in the F1TENTH geometry;
//! occupancy crops sample a synthetic 2000 x 2000 px map of 0.05 m. Each figure is the median of
//! `R` runs over `N` frames. Single-threaded rates are given per wall-clock second and, on
//! Linux, per second of the thread's CPU time (which a busy machine does not distort);
//! "per core" divides the parallel rate by the rayon thread count.

use std::hint::black_box;
use std::time::Instant;

use lidar_encode::{
    encode_occupancy_batch, encode_scans, LidarImage, LidarImageParams, MapView, OccupancyGrid,
    OccupancyParams, Par, PolarBarChart, PolarBarChartParams, Pose, Sampling, ScanEncoder,
    ScanGeometry, ScanVector,
};

struct Args {
    json: bool,
    frames: usize,
    runs: usize,
}

fn parse_args() -> Args {
    let mut args = Args {
        json: false,
        frames: 1024,
        runs: 5,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| -> usize {
            it.next()
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{name} needs a positive integer"))
        };
        match a.as_str() {
            "--json" => args.json = true,
            "--frames" => args.frames = value("--frames").max(1),
            "--runs" => args.runs = value("--runs").max(1),
            other => panic!("unknown argument {other}; use --json, --frames N, --runs R"),
        }
    }
    args
}

/// SplitMix64 uniform numbers in `[lo, hi)`.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        lo + (hi - lo) * ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn synthetic_scans(geometry: &ScanGeometry, n: usize, rng: &mut Rng) -> Vec<f32> {
    let mut scans = Vec::with_capacity(n * geometry.n_rays);
    let radius = 12.0;
    for _ in 0..n {
        let (px, py, yaw) = (
            rng.uniform(-8.0, 8.0),
            rng.uniform(-8.0, 8.0),
            rng.uniform(-3.1, 3.1),
        );
        for i in 0..geometry.n_rays {
            let (dy, dx) = (yaw + f64::from(geometry.ray_angle(i))).sin_cos();
            let b = px * dx + py * dy;
            let t = -b + (b * b - (px * px + py * py - radius * radius)).sqrt();
            let r = if rng.uniform(0.0, 1.0) < 0.01 {
                f64::NAN
            } else {
                t
            };
            scans.push(r as f32);
        }
    }
    scans
}

/// CPU time of the calling thread, seconds (Linux; `None` elsewhere).
fn thread_cpu_secs() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// Median wall-clock and thread-CPU seconds of one call of `f`, over `runs` runs that each
/// repeat `f` for at least 0.2 s (the CPU clock ticks coarsely), after one warm-up call.
fn median_secs(runs: usize, mut f: impl FnMut()) -> (f64, Option<f64>) {
    let start = Instant::now();
    f();
    let reps = (0.2 / start.elapsed().as_secs_f64().max(1e-6)).ceil() as usize;
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let (start, cpu_start) = (Instant::now(), thread_cpu_secs());
        for _ in 0..reps {
            f();
        }
        wall.push(start.elapsed().as_secs_f64() / reps as f64);
        if let (Some(a), Some(b)) = (cpu_start, thread_cpu_secs()) {
            cpu.push((b - a) / reps as f64);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let cpu = (cpu.len() == runs).then(|| median(cpu));
    (median(wall), cpu)
}

struct Row {
    name: &'static str,
    frame_bytes: usize,
    single: f64,
    single_cpu: Option<f64>,
    parallel: f64,
}

fn bench_scans<T: Copy + Default + Send, E: ScanEncoder<T>>(
    name: &'static str,
    enc: &E,
    scans: &[f32],
    args: &Args,
) -> Row {
    let n = scans.len() / enc.n_rays();
    let mut out = vec![T::default(); n * enc.frame_len()];
    let single = median_secs(args.runs, || {
        encode_scans(enc, black_box(scans), &mut out, Par::Seq).unwrap();
        black_box(&out);
    });
    let (parallel, _) = median_secs(args.runs, || {
        encode_scans(enc, black_box(scans), &mut out, Par::Rayon).unwrap();
        black_box(&out);
    });
    let n = n as f64;
    Row {
        name,
        frame_bytes: enc.frame_len() * std::mem::size_of::<T>(),
        single: n / single.0,
        single_cpu: single.1.map(|t| n / t),
        parallel: n / parallel,
    }
}

fn bench_occupancy(
    name: &'static str,
    sampling: Sampling,
    map: &MapView<'_>,
    poses: &[Pose],
    args: &Args,
) -> Row {
    let grid = OccupancyGrid::new(OccupancyParams {
        sampling,
        ..OccupancyParams::default()
    })
    .unwrap();
    let mut out = vec![0u8; poses.len() * grid.frame_len()];
    let single = median_secs(args.runs, || {
        encode_occupancy_batch(&grid, map, black_box(poses), &mut out, Par::Seq).unwrap();
        black_box(&out);
    });
    let (parallel, _) = median_secs(args.runs, || {
        encode_occupancy_batch(&grid, map, black_box(poses), &mut out, Par::Rayon).unwrap();
        black_box(&out);
    });
    let n = poses.len() as f64;
    Row {
        name,
        frame_bytes: grid.frame_len(),
        single: n / single.0,
        single_cpu: single.1.map(|t| n / t),
        parallel: n / parallel,
    }
}

fn main() {
    let args = parse_args();
    let geometry = ScanGeometry::default();
    let mut rng = Rng(0);
    let scans = synthetic_scans(&geometry, args.frames, &mut rng);

    // A 100 m x 100 m map with a ring-shaped drivable band, as large as the track maps.
    let side = 2000;
    let map_data: Vec<u8> = (0..side * side)
        .map(|i| {
            let (row, col) = ((i / side) as f64 - 1000.0, (i % side) as f64 - 1000.0);
            let r = (row * row + col * col).sqrt() * 0.05;
            u8::from((20.0..24.0).contains(&r)) * 255
        })
        .collect();
    let map = MapView::new(&map_data, side, side, 0.05, (-50.0, -50.0)).unwrap();
    let poses: Vec<Pose> = (0..args.frames)
        .map(|_| {
            let a = rng.uniform(-3.1, 3.1);
            Pose::new(
                (22.0 * a.cos()) as f32,
                (22.0 * a.sin()) as f32,
                (a + 1.57) as f32,
            )
        })
        .collect();

    let hard = PolarBarChart::new(geometry, PolarBarChartParams::default()).unwrap();
    let agent = PolarBarChart::new(geometry, PolarBarChartParams::agent()).unwrap();
    let lidar = LidarImage::new(geometry, LidarImageParams::default()).unwrap();
    let vector = ScanVector::new(geometry).unwrap();
    let rows = [
        bench_scans::<u8, _>("polar_bar_chart_hard_u8", &hard, &scans, &args),
        bench_scans::<u8, _>("polar_bar_chart_antialiased_u8", &agent, &scans, &args),
        bench_scans::<f32, _>("polar_bar_chart_antialiased_f32", &agent, &scans, &args),
        bench_scans::<f32, _>("lidar_vector_f32", &vector, &scans, &args),
        bench_scans::<u8, _>("lidar_image_u8", &lidar, &scans, &args),
        bench_occupancy(
            "occupancy_bilinear_u8",
            Sampling::Bilinear,
            &map,
            &poses,
            &args,
        ),
        bench_occupancy(
            "occupancy_nearest_u8",
            Sampling::Nearest,
            &map,
            &poses,
            &args,
        ),
    ];

    let threads = rayon::current_num_threads();
    if args.json {
        let entries: Vec<String> = rows
            .iter()
            .map(|r| {
                let cpu = r.single_cpu.map_or("null".to_owned(), |v| format!("{v:.0}"));
                format!(
                    "\"{}\":{{\"scans_per_s_single\":{:.0},\"scans_per_cpu_s_single\":{},\"scans_per_s_parallel\":{:.0},\"scans_per_s_per_core_parallel\":{:.0},\"frame_bytes\":{},\"bytes_per_1e6_frames\":{}}}",
                    r.name, r.single, cpu, r.parallel, r.parallel / threads as f64, r.frame_bytes, r.frame_bytes * 1_000_000
                )
            })
            .collect();
        println!(
            "{{\"frames\":{},\"runs\":{},\"threads\":{},\"size\":\"64x64\",\"encodings\":{{{}}}}}",
            args.frames,
            args.runs,
            threads,
            entries.join(",")
        );
    } else {
        println!(
            "{} frames, median of {} runs, {} rayon threads, images 64 x 64",
            args.frames, args.runs, threads
        );
        println!(
            "{:<32} {:>12} {:>12} {:>12} {:>12} {:>8} {:>8}",
            "encoding", "1 thread /s", "/CPU-s", "parallel /s", "par./s/core", "B/frame", "GB/1e6"
        );
        for r in &rows {
            let cpu = r.single_cpu.map_or("-".to_owned(), |v| format!("{v:.0}"));
            println!(
                "{:<32} {:>12.0} {:>12} {:>12.0} {:>12.0} {:>8} {:>8.2}",
                r.name,
                r.single,
                cpu,
                r.parallel,
                r.parallel / threads as f64,
                r.frame_bytes,
                r.frame_bytes as f64 * 1e6 / 1e9
            );
        }
    }
}
