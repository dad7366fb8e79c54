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

use anyhow::{Context, Result};
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use eval::EvalProtocol;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use model_free::train::{Loaded, Trainer};
use model_free::MfConfig;
use racing_sim::record::{render_top_view, write_mcap, EpisodeLog, TopViewParams};
use racing_sim::{run_episode, Track};
use run::cli::{ExportArgs, PolicyArgs, TrainArgs};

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

/// The track and the policy read back from its checkpoint (`eval`, `record`).
fn load_policy(p: &PolicyArgs) -> Result<(Arc<Track>, Loaded)> {
    let track = load_track(&p.track.track, p.track.start.as_deref())?;
    Ok((track, Loaded::read(&p.checkpoint)?))
}

#[derive(Args)]
struct EvalArgs {
    #[command(flatten)]
    policy: PolicyArgs,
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
    policy: PolicyArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn main() -> Result<()> {
    // Subnormal gradients make f32 products microcode-slow (see `nn::flush_subnormals`).
    nn::flush_subnormals();
    let matches = run::cli::with_defaults(Cli::command(), "ppo", "columbia").get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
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
    a.check_resume_flags().map_err(anyhow::Error::msg)?;
    if a.resume {
        run::invocation::check_resume(&a.out, &a.track.track, a.track.start.as_deref(), a.seed)?;
    }
    let config = if a.resume {
        let path = a.out.join("config.toml");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("--resume: {} is not a run directory", a.out.display()))?;
        MfConfig::from_resolved_toml(&text, &path.display().to_string())?
    } else {
        MfConfig::load_stack(&a.config.config, &a.config.sets)?
    };
    let budget = a.steps.unwrap_or(config.run.steps);
    let track = load_track(&a.track.track, a.track.start.as_deref())?;
    let algo = config.algo.name();
    let spec = (a.track.track.as_str(), a.track.start.as_deref());
    let mut trainer = Trainer::new(config, track, spec, a.seed, &a.out, a.resume, budget)?;
    eprintln!(
        "{}: {algo} on {}, seed {}, {budget} agent steps",
        a.out.display(),
        a.track.track,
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
    let (track, mut loaded) = load_policy(&a.policy)?;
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
    let (track, mut loaded) = load_policy(&a.policy)?;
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
