//! `cargo xtask bench sim|encode|nn|rssm|mlp`: speed figures, printed (and as JSON with `--json`).
//!
//! `sim` runs here; the others run their crates' benchmark examples in release mode.

use std::process::Command;
use std::time::Instant;

use ::classical::FollowTheGap;
use anyhow::{bail, Context};
use racing_sim::lidar::{CastScratch, LidarParams, ParryCaster, SegmentCaster};
use racing_sim::track::WallSource;
use racing_sim::{EnvParams, EpisodeMode, Policy, RacingEnv, VecEnv, VecOutcome, VecStep};

use crate::cli::TrackFlags;

/// Which benchmark `cargo xtask bench` runs.
#[derive(clap::Subcommand, Debug)]
pub enum Bench {
    /// Simulator speed (steps/s, scan cost, VecEnv).
    Sim(SimFlags),
    /// LiDAR encoding speed (runs lidar-encode's bench) [args: --json].
    Encode(ExampleArgs),
    /// World-model step speed beside PyTorch's workload (nn's bench) [args: full|rssm, --json].
    Nn(ExampleArgs),
    /// RSSM observe fwd+bwd, GRU vs LS3C [args: --json].
    Rssm(ExampleArgs),
    /// Acting latency of a 4x400 ELU MLP on one input.
    Mlp(ExampleArgs),
}

/// The flags of `cargo xtask bench sim`.
#[derive(clap::Args, Debug)]
pub struct SimFlags {
    #[command(flatten)]
    track: TrackFlags,
    /// Print the figures as JSON.
    #[arg(long)]
    json: bool,
}

/// The arguments of a benchmark that runs a crate's example: passed on to it unread, so the
/// example's own parser owns them.
#[derive(clap::Args, Debug)]
pub struct ExampleArgs {
    /// Passed to the example as given.
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "ARGS"
    )]
    args: Vec<String>,
}

/// Runs one benchmark.
pub fn run(bench: &Bench) -> anyhow::Result<()> {
    match bench {
        Bench::Sim(flags) => sim(flags),
        Bench::Encode(e) => example("lidar-encode", "bench_encode", &e.args),
        Bench::Nn(e) => example("nn", "world_model_step", &e.args),
        Bench::Rssm(e) => example("rssm", "bench_rssm", &e.args),
        Bench::Mlp(e) => example("nn", "mlp_latency", &e.args),
    }
}

fn example(package: &str, name: &str, args: &[String]) -> anyhow::Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args([
            "run",
            "--release",
            "-q",
            "-p",
            package,
            "--example",
            name,
            "--",
        ])
        .args(args)
        .status()
        .with_context(|| format!("running the {package} benchmark"))?;
    if !status.success() {
        bail!("{package} benchmark failed: {status}");
    }
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn sim(flags: &SimFlags) -> anyhow::Result<()> {
    let spec = flags.track.track.as_str();

    let load_ms = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                let _ = crate::cli::load_track(spec, flags.track.start.as_deref());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    );
    let track = flags.track.load()?;
    let name = track.name.as_str();
    let params = EnvParams::default();

    // Scan-only cost at poses along the centreline, both casters.
    let lidar = LidarParams::default();
    let fast = SegmentCaster::for_track(lidar.clone(), &track, WallSource::Mesh);
    let parry = ParryCaster::new(lidar.clone(), &track.walls);
    let cl = &track.centreline;
    let poses: Vec<_> = (0..200)
        .map(|k| {
            let s = k as f32 / 200.0 * cl.length;
            (cl.point_at(s), cl.heading_at(s))
        })
        .collect();
    let mut out = vec![0.0; lidar.n_rays];
    let mut scratch = CastScratch::default();
    let scan_us = median(
        (0..7)
            .map(|_| {
                let t = Instant::now();
                for &(p, yaw) in &poses {
                    fast.scan(p, yaw, &mut out, &mut scratch);
                }
                t.elapsed().as_secs_f64() * 1e6 / poses.len() as f64
            })
            .collect(),
    );
    let parry_us = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                for &(p, yaw) in poses.iter().step_by(10) {
                    parry.scan(p, yaw, &mut out);
                }
                t.elapsed().as_secs_f64() * 1e6 / poses.len().div_ceil(10) as f64
            })
            .collect(),
    );

    // Agent steps driven by follow-the-gap; only `env.step` is timed.
    let mut env = RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Eval)?;
    let mut driver = FollowTheGap::default().with_vehicle(&params.vehicle);
    let mut rounds = Vec::new();
    let mut obs = env.reset(Some(0));
    for _ in 0..5 {
        let mut timed = 0.0;
        for _ in 0..2000 {
            let action = driver.act(&obs);
            let t = Instant::now();
            let step = env.step(action)?;
            timed += t.elapsed().as_secs_f64();
            obs = if step.done() {
                env.reset(None)
            } else {
                step.obs
            };
        }
        rounds.push(2000.0 / timed);
    }
    let steps_per_s = median(rounds);

    // The same with the driver's time counted: the work one agent step is when the policy runs.
    // 10,000 agent steps a round: shorter rounds (2,000 steps, 50 ms) were moved by single
    // preemptions of the VM by ±30 %.
    let mut obs = env.reset(Some(0));
    let mut one_core_round = || -> anyhow::Result<f64> {
        let t = Instant::now();
        for _ in 0..10_000 {
            let step = env.step(driver.act(&obs))?;
            obs = if step.done() {
                env.reset(None)
            } else {
                step.obs
            };
        }
        Ok(10_000.0 / t.elapsed().as_secs_f64())
    };
    let with_driver_per_s = median((0..5).map(|_| one_core_round()).collect::<Result<_, _>>()?);

    // VecEnv throughput, follow-the-gap driving: `step` (actions chosen on the calling thread,
    // then stepped in parallel), `step_with` (each driver acts on its environment's thread) and
    // `step_with_into` (the same, the observations written into the caller's buffers). The
    // host's speed drifts over minutes, so each round runs the one-core reference right before
    // it and the ratio is the median of the per-round ratios.
    let mut vec_rows = Vec::new();
    for threads in [1usize, 2] {
        for n in [2usize, 8] {
            for mode in ["step", "step_with", "step_with_into"] {
                let mut venv = VecEnv::new(
                    track.clone(),
                    params.clone(),
                    EpisodeMode::Train,
                    n,
                    threads,
                )?;
                let mut obs = venv.reset(0);
                let mut out = vec![VecOutcome::default(); n];
                let mut drivers: Vec<FollowTheGap> = (0..n)
                    .map(|_| FollowTheGap::default().with_vehicle(&params.vehicle))
                    .collect();
                let iters = 10_000 / n;
                let (mut rates, mut ratios) = (Vec::new(), Vec::new());
                for _ in 0..5 {
                    let one = one_core_round()?;
                    let t = Instant::now();
                    for _ in 0..iters {
                        if mode == "step_with_into" {
                            venv.step_with_into(&mut drivers, &mut obs, &mut out)?;
                            continue;
                        }
                        let steps = if mode == "step" {
                            let actions: Vec<_> = drivers
                                .iter_mut()
                                .zip(&obs)
                                .map(|(d, o)| d.act(o))
                                .collect();
                            venv.step(&actions)?
                        } else {
                            venv.step_with(&mut drivers, &obs)?
                        };
                        obs = steps.into_iter().map(VecStep::into_next_obs).collect();
                    }
                    let rate = (iters * n) as f64 / t.elapsed().as_secs_f64();
                    rates.push(rate);
                    ratios.push(rate / one);
                }
                let sps = median(rates);
                vec_rows.push(serde_json::json!({
                    "envs": n, "threads": threads, "method": mode, "steps_per_s": sps,
                    "vs_one_core_with_driver": median(ratios),
                }));
            }
        }
    }

    let report = serde_json::json!({
        "track": name,
        "wall_segments": fast.n_segments(),
        "track_load_ms": load_ms,
        "scan_us": scan_us,
        "parry_scan_us": parry_us,
        "agent_steps_per_s_one_core": steps_per_s,
        "agent_steps_per_s_one_core_with_driver": with_driver_per_s,
        "physics_steps_per_agent_step": params.action_repeat,
        "rays": lidar.n_rays,
        "vec_env": vec_rows,
    });
    if flags.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "track {name}: {} wall segments, load {load_ms:.0} ms",
            fast.n_segments()
        );
        println!(
            "scan (1080 rays): {scan_us:.1} µs segment caster, {parry_us:.1} µs parry BVH ({:.1}x)",
            parry_us / scan_us
        );
        println!(
            "agent step ({} physics steps + scan): {:.0} steps/s on one core ({:.1} µs/step)",
            params.action_repeat,
            steps_per_s,
            1e6 / steps_per_s
        );
        println!(
            "with follow-the-gap choosing each action: {with_driver_per_s:.0} steps/s on one core"
        );
        for r in &vec_rows {
            println!(
                "VecEnv {} envs on {} thread(s), {}: {:.0} steps/s ({:.2}x one core with the driver)",
                r["envs"],
                r["threads"],
                r["method"].as_str().unwrap_or(""),
                r["steps_per_s"].as_f64().unwrap_or(0.0),
                r["vs_one_core_with_driver"].as_f64().unwrap_or(0.0)
            );
        }
    }
    Ok(())
}
