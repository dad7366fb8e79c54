//! `model-free`: train, evaluate and record the model-free baselines (PPO, SAC, D4PG, MPO).
//!
//! ```text
//! model-free train  --config ppo --track columbia --seed 0 --out runs/NAME [--set k=v]... [--steps N] [--resume]
//! model-free eval   --checkpoint runs/NAME --track austria [--episodes 5]
//! model-free record --checkpoint runs/NAME --track austria --out runs/NAME/record
//! model-free export --checkpoint runs/NAME --out runs/NAME/policy
//! ```

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use eval::EvalProtocol;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use model_free::train::{Loaded, Trainer};
use model_free::MfConfig;
use racing_sim::record::{render_top_view, write_mcap, EpisodeLog, TopViewParams};
use racing_sim::{run_episode, Track};

#[derive(Parser)]
#[command(
    name = "model-free",
    about = "Train, evaluate and record PPO, SAC, D4PG and MPO on racing-sim"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Compute threads of the networks (0 = all cores). Same seed and thread count give the
    /// same numbers.
    #[arg(long, global = true, default_value_t = 0)]
    threads: usize,
}

#[derive(Subcommand)]
enum Command {
    /// Train a learner; writes config.toml, metrics.jsonl, eval.jsonl and checkpoints/ to --out.
    Train(TrainArgs),
    /// Evaluate a checkpoint with the paper's protocol (grid start, 40 s, mode action).
    Eval(EvalArgs),
    /// Record one evaluation episode of a checkpoint: an .mcap log and a PNG of the line.
    Record(RecordArgs),
    /// Write a checkpoint's policy (weights, config, observation statistics; no optimiser state
    /// or replay): a folder `eval` and `record` accept.
    Export(ExportArgs),
}

#[derive(Args)]
struct ExportArgs {
    /// A run directory (its newest checkpoint) or a checkpoint folder.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct TrainArgs {
    /// A preset (ppo, sac, d4pg, mpo) or a TOML file.
    #[arg(long, default_value = "ppo")]
    config: String,
    /// A shipped track's name, or a path: a racecar_gym track folder, a ROS map .yaml, or a
    /// centreline .csv.
    #[arg(long, default_value = "columbia")]
    track: String,
    /// Start pose `X,Y,YAW` (m, m, rad) for a ROS map without a `start_pose` key.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run directory.
    #[arg(long)]
    out: PathBuf,
    /// Agent-step budget of this invocation (default `run.steps`); a resumed run continues up
    /// to it. Schedules such as PPO's learning-rate annealing follow `run.steps`, not this.
    #[arg(long)]
    steps: Option<u64>,
    /// Config overrides, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Continue the run in --out from its newest checkpoint (with the run's own config).
    #[arg(long)]
    resume: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// A trained policy and the track it drives on (`eval`, `record`).
#[derive(Args)]
struct PolicyOnTrack {
    /// A run directory (its newest checkpoint, else its exported `policy/`) or a checkpoint
    /// folder.
    #[arg(long)]
    checkpoint: PathBuf,
    /// The track (name or path, as for train).
    #[arg(long, default_value = "columbia")]
    track: String,
    /// Start pose for a ROS map without a `start_pose` key.
    #[arg(long, value_name = "X,Y,YAW")]
    start: Option<String>,
}

impl PolicyOnTrack {
    /// The track and the policy read back from its checkpoint.
    fn load(&self) -> Result<(Arc<Track>, Loaded)> {
        let track = load_track(&self.track, self.start.as_deref())?;
        Ok((track, Loaded::read(&self.checkpoint)?))
    }
}

#[derive(Args)]
struct EvalArgs {
    #[command(flatten)]
    policy: PolicyOnTrack,
    /// Episodes.
    #[arg(long, default_value_t = 5)]
    episodes: usize,
    /// Print the evaluation as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RecordArgs {
    #[command(flatten)]
    policy: PolicyOnTrack,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn main() -> Result<()> {
    // Subnormal gradients make f32 products microcode-slow (see `nn::flush_subnormals`).
    nn::flush_subnormals();
    let cli = Cli::parse();
    nn::threads::set_threads(cli.threads);
    match cli.command {
        Command::Train(a) => train(a),
        Command::Eval(a) => evaluate(a),
        Command::Record(a) => record(a),
        Command::Export(a) => {
            let ckpt = model_free::checkpoint::resolve(&a.checkpoint)?;
            let bytes = model_free::checkpoint::export_policy(&ckpt, &a.out)?;
            println!(
                "wrote {} ({bytes} bytes of weights) from {}",
                a.out.display(),
                ckpt.display()
            );
            Ok(())
        }
    }
}

/// The track a `--track` value names (see `racing_track::TrackSource`), with `--start`.
fn load_track(spec: &str, start: Option<&str>) -> Result<Arc<Track>> {
    let start = start.map(racing_sim::track::parse_pose).transpose()?;
    Ok(Arc::new(racing_sim::track::resolve_track(spec, start)?))
}

fn train(a: TrainArgs) -> Result<()> {
    let config = if a.resume {
        if !a.sets.is_empty() {
            bail!("--set cannot change a run being resumed (its config.toml is used)");
        }
        let path = a.out.join("config.toml");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("--resume: {} is not a run directory", a.out.display()))?;
        MfConfig::from_resolved_toml(&text, &path.display().to_string())?
    } else {
        MfConfig::load(&a.config, &a.sets)?
    };
    let budget = a.steps.unwrap_or(config.run.steps);
    let track = load_track(&a.track, a.start.as_deref())?;
    let algo = config.algo.name();
    let mut trainer = Trainer::new(config, track, &a.track, a.seed, &a.out, a.resume, budget)?;
    eprintln!(
        "{}: {algo} on {}, seed {}, {budget} agent steps",
        a.out.display(),
        a.track,
        a.seed
    );
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(budget), ProgressDrawTarget::stderr_with_hz(4));
        b.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} steps {msg}")?
                .progress_chars("=> "),
        );
        b
    };
    trainer.run(budget, |p| {
        bar.set_position(p.steps);
        let eval = p
            .last_eval
            .map_or_else(|| "-".into(), |e| format!("{e:.3}"));
        bar.set_message(format!(
            "| {:.0} steps/s | eval progress {eval}",
            p.steps_per_s
        ));
    })?;
    bar.finish();
    let curve = trainer.run_dir().eval_curve()?;
    let best = curve.iter().map(|p| p.progress).fold(f32::NAN, f32::max);
    eprintln!("done: best evaluation progress {best:.3}");
    Ok(())
}

fn evaluate(a: EvalArgs) -> Result<()> {
    let (track, mut loaded) = a.policy.load()?;
    let protocol = EvalProtocol {
        episodes: a.episodes,
        ..EvalProtocol::default()
    };
    let mut env = protocol.env(track, &loaded.config.env)?;
    let path = loaded.path.clone();
    let mut driver = loaded.driver()?;
    let result = protocol.run_in_mode(&mut env, &mut driver)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        let g = &result.aggregate;
        println!(
            "{} on {}: progress {:.4} (min {:.4}, max {:.4}) over {} episodes, {} collisions, {:.2} m/s ({})",
            result.policy,
            result.track,
            g.progress.mean,
            g.progress.min,
            g.progress.max,
            g.episodes,
            g.collisions,
            g.mean_speed,
            path.display()
        );
    }
    Ok(())
}

fn record(a: RecordArgs) -> Result<()> {
    let (track, mut loaded) = a.policy.load()?;
    let protocol = EvalProtocol::default();
    let mut env = protocol.env(track.clone(), &loaded.config.env)?;
    let p = loaded.config.env.clone();
    let mut driver = loaded.driver()?;
    let mut log = EpisodeLog::default();
    let summary = run_episode(
        &mut env,
        &mut driver,
        Some(protocol.seed),
        |action, step| log.push(action, step),
    )?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mcap = a.out.join("episode.mcap");
    let png = a.out.join("trajectory.png");
    write_mcap(&mcap, &log, &p.lidar, p.vehicle.lidar_offset)?;
    render_top_view(&png, &track, &log, &TopViewParams::default())?;
    println!(
        "progress {:.3}, laps {}, collision {}; wrote {} and {}",
        summary.best_lap_progress,
        summary.laps,
        summary.collision,
        mcap.display(),
        png.display()
    );
    Ok(())
}
