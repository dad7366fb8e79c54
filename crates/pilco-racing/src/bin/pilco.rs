//! `pilco`: train and evaluate PILCO on racing-sim.
//!
//! ```text
//! pilco train --config pilco --track columbia --seed 0 --out runs/NAME [--set k=v]... [--steps N] [--resume]
//! pilco eval  --checkpoint runs/NAME --track columbia [--episodes 5] [--json]
//! pilco record --checkpoint runs/NAME --track columbia --out runs/NAME/record
//! ```

use anyhow::{bail, Result};
use eval::EvalProtocol;
use pilco_racing::checkpoint::LoadedPolicy;
use pilco_racing::{PilcoConfig, Trainer};
use racing_sim::record::record_episode;
use run::cli::{Cli, EvalArgs, LearnerCommand, RecordArgs, TrainArgs};

/// The learner's subcommands, with the shared arguments.
type Command = LearnerCommand<EvalArgs, RecordArgs>;

fn main() -> Result<()> {
    let cli = Cli::<Command>::parse_for(
        "pilco",
        "Train and evaluate PILCO (GP dynamics, moment matching, RBF policy) on racing-sim",
        "pilco",
        "columbia",
    );
    nn::threads::set_threads(cli.threads);
    match cli.command {
        Command::Train(a) => train(a),
        Command::Eval(a) => evaluate(a),
        Command::Record(a) => record(a),
        Command::Export(a) => bail!(
            "pilco export: a checkpoint is already a policy folder (config.toml and \
             weights.safetensors); pass {} to eval as it is",
            a.checkpoint.display()
        ),
    }
}

fn train(a: TrainArgs) -> Result<()> {
    a.check_resume()?;
    let config = match a.resumed_config()? {
        Some((text, origin)) => PilcoConfig::from_resolved_toml(&text, &origin)?,
        None => PilcoConfig::load_stack(&a.config.config, &a.config.sets)?,
    };
    let budget = a.steps.unwrap_or(config.run.steps);
    let track = a.track.load()?;
    let spec = (a.track.track.as_str(), a.track.start.as_deref());
    let mut trainer = Trainer::new(config, track, spec, a.seed, &a.out, a.resume, budget)?;
    eprintln!(
        "{}: PILCO on {}, seed {}, {budget} real agent steps",
        a.out.display(),
        a.track.track,
        a.seed
    );
    let quiet = a.quiet;
    trainer.run(budget, |p| {
        if !quiet {
            let m = &p.metrics;
            let eval = p
                .last_eval
                .map_or_else(|| "-".into(), |e| format!("{e:.3}"));
            eprintln!(
                "iteration {} | {} steps | GP on {} | cost predicted {:.2} real {:.2} | episode {} steps{} | {:.1} s learn | eval progress {eval}",
                m.iteration,
                p.steps,
                m.gp_transitions,
                m.predicted_cost,
                m.episode.cost,
                m.episode.steps,
                if m.episode.collision { " (wall)" } else { "" },
                m.learn_seconds,
            );
        }
    })?;
    let curve = trainer.run_dir().eval_curve()?;
    let best = curve.iter().map(|p| p.progress).fold(f32::NAN, f32::max);
    eprintln!("done: best evaluation progress {best:.3}");
    Ok(())
}

fn evaluate(a: EvalArgs) -> Result<()> {
    let track = a.policy.track.load()?;
    let mut loaded = LoadedPolicy::read(&a.policy.checkpoint, track.clone())?;
    let protocol = EvalProtocol {
        episodes: a.episodes.unwrap_or(loaded.config.run.eval_episodes),
        ..EvalProtocol::default()
    };
    let mut env = protocol.env(track, &loaded.config.env)?;
    let result = protocol.run(&mut env, &mut loaded.driver)?;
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
            loaded.path.display()
        );
    }
    Ok(())
}

fn record(a: RecordArgs) -> Result<()> {
    let track = a.policy.track.load()?;
    let mut loaded = LoadedPolicy::read(&a.policy.checkpoint, track.clone())?;
    let protocol = EvalProtocol::default();
    let mut env = protocol.env(track, &loaded.config.env)?;
    println!(
        "{}",
        record_episode(&mut env, &mut loaded.driver, Some(protocol.seed), &a.out)?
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
        run::cli::with_defaults(Cli::<Command>::command(), "pilco", "columbia").debug_assert();
    }
}
