//! `model-free`: train, evaluate and record the model-free baselines (PPO, SAC, D4PG, MPO).
//!
//! ```text
//! model-free train  --config ppo --track columbia --seed 0 --out runs/NAME [--set k=v]... [--steps N] [--resume]
//! model-free eval   --checkpoint runs/NAME --track austria [--episodes 5]
//! model-free record --checkpoint runs/NAME --track austria --out runs/NAME/record
//! model-free export --checkpoint runs/NAME --out runs/NAME/policy
//! ```
//!
//! `export` writes the weights the learner acts with only; its `--checkpoint` may be an exported
//! policy too, which converts a policy exported with its critics (`--out` the same folder
//! rewrites it in place).

use std::sync::Arc;

use anyhow::Result;
use eval::EvalProtocol;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use model_free::train::{Loaded, Trainer};
use model_free::MfConfig;
use racing_sim::record::record_episode;
use racing_sim::Track;
use run::cli::{Cli, EvalArgs, LearnerCommand, PolicyArgs, RecordArgs, TrainArgs};

/// The learner's subcommands, with the shared arguments.
type Command = LearnerCommand<EvalArgs, RecordArgs>;

/// The track and the policy read back from its checkpoint (`eval`, `record`).
fn load_policy(p: &PolicyArgs) -> Result<(Arc<Track>, Loaded)> {
    let track = p.track.load()?;
    Ok((track, Loaded::read(&p.checkpoint)?))
}

fn main() -> Result<()> {
    // Subnormal gradients make f32 products microcode-slow (see `nn::flush_subnormals`).
    nn::flush_subnormals();
    let cli = Cli::<Command>::parse_for(
        "model-free",
        "Train, evaluate and record PPO, SAC, D4PG and MPO on racing-sim",
        "ppo",
        "columbia",
    );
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

fn train(a: TrainArgs) -> Result<()> {
    a.check_resume()?;
    let config = match a.resumed_config()? {
        Some((text, origin)) => MfConfig::from_resolved_toml(&text, &origin)?,
        None => MfConfig::load_stack(&a.config.config, &a.config.sets)?,
    };
    let budget = a.steps.unwrap_or(config.run.steps);
    let track = a.track.load()?;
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
        episodes: a.episodes.unwrap_or(loaded.config.run.eval_episodes),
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
    let mut env = protocol.env(track, &loaded.config.env)?;
    let mut driver = loaded.driver()?;
    println!(
        "{}",
        record_episode(&mut env, &mut driver, Some(protocol.seed), &a.out)?
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// clap's own consistency checks, on the command as `main` builds it.
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        run::cli::with_defaults(Cli::<Command>::command(), "ppo", "columbia").debug_assert();
    }
}
