//! `dreamer`: train, evaluate and record Dreamer agents on the racing tracks.
//!
//! ```text
//! dreamer train  --config cpu --track austria --seed 0 --out runs/NAME [--set k=v]... [--resume]
//! dreamer eval   --checkpoint runs/NAME --track columbia [--episodes 5] [--action mean]
//! dreamer eval   --checkpoint runs/NAME --track my_maps/lab.yaml --start 0.5,0,0
//! dreamer record --checkpoint runs/NAME --track austria --out runs/NAME/record
//! dreamer export --checkpoint runs/NAME/checkpoints/step-N --out runs/NAME/policy
//! dreamer soak   --out runs/soak [--kills 20] [--steps 3000] [--config debug]
//! ```

#[path = "dreamer/soak.rs"]
mod soak;

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use dreamer_agent::checkpoint::{self, Counters};
use dreamer_agent::train::{eval_protocol, MetricsRecord, Progress, TrainOptions, Trainer};
use dreamer_agent::{Agent, DreamerConfig, EvalAction};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use racing_sim::record::record_episode;
use racing_sim::Track;
use run::cli::{Cli, ExportArgs, LearnerCommand, TrainArgs};
use run::Invocation;

#[derive(Subcommand)]
enum Command {
    #[command(flatten)]
    Learner(LearnerCommand<DreamerEvalArgs, DreamerRecordArgs>),
    /// Crash safety: kill a small training run with SIGKILL again and again, resume it each
    /// time, and compare it with an uninterrupted run of the same seed.
    Soak(soak::SoakArgs),
}

/// How `dreamer eval` and `dreamer record` act.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ActionArg {
    /// tanh of the actor's mean, posterior mean.
    Mean,
    /// DreamerV1's most likely of 100 samples, sampled posterior.
    #[value(name = "best_of_100")]
    BestOf100,
    /// Each of the two, one after the other.
    All,
    /// tanh of the actor's mean on a sampled posterior (the two modes' halves crossed).
    #[value(name = "mean_sampled_latent")]
    MeanSampledLatent,
    /// The most likely of 100 samples on the posterior mean.
    #[value(name = "best_of_100_mean_latent")]
    BestOf100MeanLatent,
    /// All four: the two modes and their halves crossed, which tells whether the latent or the
    /// action choice makes them differ.
    Crossed,
}

impl ActionArg {
    fn modes(self) -> Vec<EvalAction> {
        match self {
            ActionArg::Mean => vec![EvalAction::Mean],
            ActionArg::BestOf100 => vec![EvalAction::BestOf100],
            ActionArg::All => vec![EvalAction::BestOf100, EvalAction::Mean],
            ActionArg::MeanSampledLatent => vec![EvalAction::MeanSampledLatent],
            ActionArg::BestOf100MeanLatent => vec![EvalAction::BestOf100MeanLatent],
            ActionArg::Crossed => EvalAction::ALL.to_vec(),
        }
    }
}

#[derive(Args)]
struct DreamerEvalArgs {
    #[command(flatten)]
    common: run::cli::EvalArgs,
    /// How the agent acts.
    #[arg(long, value_enum, default_value = "all")]
    action: ActionArg,
}

#[derive(Args)]
struct DreamerRecordArgs {
    #[command(flatten)]
    common: run::cli::RecordArgs,
    /// How the agent acts.
    #[arg(long, value_enum, default_value = "best_of_100")]
    action: ActionArg,
}

fn main() -> Result<()> {
    nn::reuse_freed_memory();
    // Late in a run subnormal gradients made every update 4x slower (see `nn::flush_subnormals`).
    nn::flush_subnormals();
    let cli = Cli::<Command>::parse_for(
        "dreamer",
        "Train, evaluate and record Dreamer agents on racing-sim",
        "cpu",
        "austria",
    );
    if cli.threads > 0 {
        nn::threads::set_threads(cli.threads);
    }
    match cli.command {
        Command::Learner(LearnerCommand::Train(a)) => train(a),
        Command::Learner(LearnerCommand::Eval(a)) => evaluate(a),
        Command::Learner(LearnerCommand::Record(a)) => record(a),
        Command::Learner(LearnerCommand::Export(a)) => export(a),
        Command::Soak(a) => soak::soak(a),
    }
}

/// The indicatif bar: agent steps, updates, last evaluation, steps/s, and the latest round's
/// learning diagnostics.
struct Bar {
    bar: ProgressBar,
    last_eval: Option<f32>,
    diagnostics: String,
}

impl Progress for Bar {
    fn step(&mut self, c: &Counters, total: u64) {
        if c.env_steps.is_multiple_of(50) || c.env_steps == total {
            self.bar.set_length(total);
            self.bar.set_position(c.env_steps);
            let eval = self
                .last_eval
                .map_or_else(|| "-".to_string(), |p| format!("{p:.3}"));
            self.bar.set_message(format!(
                "updates {} | eval progress {eval}{}",
                c.train_steps, self.diagnostics
            ));
        }
    }

    fn eval(&mut self, _step: u64, progress: f32) {
        self.last_eval = Some(progress);
    }

    fn round(&mut self, r: &MetricsRecord) {
        let v = |k: &str| eval::metric(&r.loss, k).copied().unwrap_or(f32::NAN);
        self.diagnostics = format!(
            " | reward EV {:.2} | crash acc {:.2} | motor {:+.2}±{:.2} steer {:+.2}±{:.2} | return {:.1}/{:.1}",
            v("diag/reward_ev"),
            v("diag/pcont_acc_terminal"),
            v("diag/actor_mean_motor"),
            v("diag/actor_std_motor"),
            v("diag/actor_mean_steer"),
            v("diag/actor_std_steer"),
            v("diag/imag_return_start"),
            v("diag/real_return_start"),
        );
    }
}

fn train(a: TrainArgs) -> Result<()> {
    a.check_resume()?;
    let config = if a.resume {
        DreamerConfig::default() // replaced by the run's saved config
    } else {
        DreamerConfig::load_stack(&a.config.config, &a.config.sets)?
    };
    let opts = TrainOptions {
        config,
        track: a.track.load()?,
        seed: a.seed,
        out: a.out.clone(),
        resume: a.resume,
        steps: a.steps,
        stop_after: None,
    };
    let mut trainer = Trainer::new(&opts)?;
    let mut invocation =
        Invocation::capture(&a.track.track, a.track.start.as_deref(), a.seed, a.resume);
    invocation.budget = a.steps;
    invocation.append(&a.out)?;
    let [wm, actor, value] = trainer.agent.param_counts();
    let cfg = &trainer.agent.config;
    eprintln!(
        "{}: {} + {:?} + {:?} on {}, seed {}; parameters: world model {wm}, actor {actor}, value {value}; {} products",
        a.out.display(),
        cfg.model.obs.name(),
        cfg.rssm.cell,
        cfg.rssm.divergence,
        a.track.track,
        a.seed,
        nn::compute::active()
    );
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr_with_hz(4));
        b.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps ({per_sec}) {msg}",
            )?
            .progress_chars("=> "),
        );
        b
    };
    let mut progress = Bar {
        bar,
        last_eval: None,
        diagnostics: String::new(),
    };
    let finished = trainer.run(None, &mut progress)?;
    progress.bar.finish();
    let curve = trainer.run_dir().eval_curve()?;
    let best = curve.iter().map(|p| p.progress).fold(f32::NAN, f32::max);
    eprintln!(
        "{}: {} agent steps, {} updates, best evaluation progress {best:.3}",
        if finished { "done" } else { "stopped" },
        trainer.counters.env_steps,
        trainer.counters.train_steps
    );
    Ok(())
}

fn load_agent(path: &Path, track: Arc<Track>) -> Result<Agent> {
    let (agent, _) = checkpoint::load_for_acting(path, track)
        .with_context(|| format!("loading {}", path.display()))?;
    Ok(agent)
}

fn evaluate(a: DreamerEvalArgs) -> Result<()> {
    let track = a.common.policy.track.load()?;
    let mut agent = load_agent(&a.common.policy.checkpoint, track.clone())?;
    let mut protocol = eval_protocol(&agent.config);
    if let Some(n) = a.common.episodes {
        protocol.episodes = n;
    }
    let mut env = protocol.env(track, &agent.config.env)?;
    let mut results = Vec::new();
    for mode in a.action.modes() {
        agent.set_eval_action(mode);
        results.push((mode, protocol.run_in_mode(&mut env, &mut agent)?));
    }
    if a.common.json {
        let json: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|(m, r)| Ok((m.name().to_string(), serde_json::to_value(r)?)))
            .collect::<Result<_>>()?;
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    println!(
        "{} on {}:",
        a.common.policy.checkpoint.display(),
        a.common.policy.track.track
    );
    for (mode, result) in &results {
        println!(" acting {}:", mode.name());
        for e in &result.episodes {
            println!(
                "  seed {:>3}: progress {:.3}, laps {}, {}, mean speed {:.2} m/s",
                e.seed,
                e.progress,
                e.laps,
                if e.collision {
                    "collision"
                } else {
                    "no collision"
                },
                e.mean_speed
            );
        }
        let agg = &result.aggregate;
        println!(
            "  mean progress {:.3} (min {:.3}, max {:.3}), collisions {}/{}",
            agg.progress.mean, agg.progress.min, agg.progress.max, agg.collisions, agg.episodes
        );
    }
    Ok(())
}

fn export(a: ExportArgs) -> Result<()> {
    // The track only sizes the observation codec; the weights do not depend on it.
    let (agent, ckpt) =
        checkpoint::load_for_acting(&a.checkpoint, Arc::new(Track::load("austria")?))
            .with_context(|| format!("loading {}", a.checkpoint.display()))?;
    let bytes = checkpoint::export_policy(&agent, &ckpt, &a.out)?;
    println!(
        "wrote {} ({:.1} MB of acting weights) from {}",
        a.out.display(),
        bytes as f64 / 1e6,
        ckpt.display()
    );
    Ok(())
}

fn record(a: DreamerRecordArgs) -> Result<()> {
    let track = a.common.policy.track.load()?;
    let mut agent = load_agent(&a.common.policy.checkpoint, track.clone())?;
    agent.set_eval_action(a.action.modes()[0]);
    let protocol = eval_protocol(&agent.config);
    let mut env = protocol.env(track, &agent.config.env)?;
    println!(
        "{}",
        record_episode(&mut env, &mut agent, Some(protocol.seed), &a.common.out)?
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// clap's own consistency checks (unique names and groups, defaults that parse), on the
    /// command as `main` builds it.
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        run::cli::with_defaults(Cli::<Command>::command(), "cpu", "austria").debug_assert();
    }
}
