//! The argument blocks every learner's binary shares (`dreamer`, `model-free`): declared once,
//! flattened into each binary's subcommands, so their flags cannot drift apart. A binary's own
//! defaults (its preset, its track) are set on the parsed command with [`with_defaults`], so
//! `--help` shows them.

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use racing_sim::Track;

use crate::RunError;

/// A learner's binary: its subcommands, and the compute threads every one of them takes.
#[derive(Parser, Debug)]
pub struct Cli<C: Subcommand> {
    /// The subcommand.
    #[command(subcommand)]
    pub command: C,
    /// Compute threads (0 = all cores). Same seed and thread count give the same numbers.
    #[arg(long, global = true, default_value_t = 0)]
    pub threads: usize,
}

impl<C: Subcommand> Cli<C> {
    /// Parses this process's arguments for the binary `name` (described by `about`), with its
    /// default preset and track ([`with_defaults`]); prints the help or the error and exits
    /// where clap would.
    pub fn parse_for(
        name: &'static str,
        about: &'static str,
        config: &'static str,
        track: &'static str,
    ) -> Self {
        let command = with_defaults(Self::command().name(name).about(about), config, track);
        Self::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit())
    }
}

/// The subcommands every learner's binary has; `eval` and `record` take the binary's own
/// arguments (`E`, `R`), which flatten [`EvalArgs`] and [`RecordArgs`] or are them. A binary with
/// more subcommands flattens this into its own enum (`#[command(flatten)]`).
#[derive(Subcommand, Debug)]
pub enum LearnerCommand<E: Args, R: Args> {
    /// Train; writes config.toml, metrics.jsonl, eval.jsonl, invocations.jsonl and checkpoints/
    /// to --out.
    Train(TrainArgs),
    /// Evaluate a checkpoint with the paper's protocol (grid start, 40 s, mode action).
    Eval(E),
    /// Record one evaluation episode of a checkpoint: an .mcap log and a PNG of the line.
    Record(R),
    /// Write a checkpoint's policy: the weights it acts with and its config (no optimiser state,
    /// replay or training-only networks), a folder `eval` and `record` accept.
    Export(ExportArgs),
}

/// `--config` and `--set`: what the run is.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct ConfigArgs {
    /// Presets or TOML files, applied in order (`--config cpu mine.toml`), each after the
    /// sources its `base` key names.
    #[arg(long, num_args = 1.., value_name = "PRESET|FILE")]
    pub config: Vec<String>,
    /// Config overrides, `section.key=value` (repeatable), applied after the configs.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// `--track` and `--start`: where it drives.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct TrackArgs {
    /// A shipped track's name, or a path: a racecar_gym track folder, a ROS map .yaml, or a
    /// centreline .csv.
    #[arg(long)]
    pub track: String,
    /// Start pose `X,Y,YAW` (m, m, rad) for a ROS map without a `start_pose` key.
    #[arg(long, value_name = "X,Y,YAW")]
    pub start: Option<String>,
}

impl TrackArgs {
    /// The track that `--track` names (a shipped name, a racecar_gym folder, a ROS map `.yaml`
    /// or a centreline `.csv`), started at `--start` when given.
    ///
    /// # Errors
    /// [`RunError::Track`] naming the track or the malformed pose.
    pub fn load(&self) -> Result<Arc<Track>, RunError> {
        let start = self
            .start
            .as_deref()
            .map(racing_sim::track::parse_pose)
            .transpose()?;
        Ok(Arc::new(racing_sim::track::resolve_track(
            &self.track,
            start,
        )?))
    }
}

/// `train`'s arguments.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct TrainArgs {
    /// The configuration.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The track.
    #[command(flatten)]
    pub track: TrackArgs,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Agent-step budget of this invocation (default: the config's); a resumed run continues
    /// up to it.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Continue the run in --out from its newest checkpoint that loads, with the run's own
    /// config.toml (--config is ignored, --set refused).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A trained policy and the track it drives on (`eval`, `record`).
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct PolicyArgs {
    /// A run directory (its newest checkpoint, else its exported `policy/`), a checkpoint
    /// folder or an exported policy.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// The track (any track, not only the one trained on).
    #[command(flatten)]
    pub track: TrackArgs,
}

/// `eval`'s arguments.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct EvalArgs {
    /// The policy and the track.
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Episodes (default: the run's evaluation episodes).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Print the evaluation as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `record`'s arguments.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct RecordArgs {
    /// The policy and the track.
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Output folder for episode.mcap and trajectory.png.
    #[arg(long)]
    pub out: PathBuf,
}

/// `export`'s arguments.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct ExportArgs {
    /// A run directory (its newest checkpoint), a checkpoint folder or an exported policy.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Output folder (`eval --checkpoint` accepts it, or the run directory holding it as
    /// `policy/`).
    #[arg(long)]
    pub out: PathBuf,
}

impl TrainArgs {
    /// Refuses `--set` with `--resume`: a resumed run keeps its own config (`--config` is
    /// ignored then, so that a sweep can repeat its command line).
    ///
    /// # Errors
    /// A message naming the flag.
    pub fn check_resume_flags(&self) -> Result<(), String> {
        if self.resume && !self.config.sets.is_empty() {
            return Err("--set cannot change a run being resumed (its config.toml is used)".into());
        }
        Ok(())
    }

    /// Everything a resume must repeat: no `--set` ([`TrainArgs::check_resume_flags`]) and the
    /// run's first `--track`, `--start` and `--seed` ([`crate::invocation::check_resume`]).
    ///
    /// # Errors
    /// [`RunError::Config`] naming the flag or the values that differ.
    pub fn check_resume(&self) -> Result<(), RunError> {
        if !self.resume {
            return Ok(());
        }
        self.check_resume_flags().map_err(RunError::Config)?;
        crate::invocation::check_resume(
            &self.out,
            &self.track.track,
            self.track.start.as_deref(),
            self.seed,
        )
    }

    /// With `--resume`, the run's own `config.toml` as `(text, path)` for the learner's resolved
    /// config reader; `None` for a new run (whose config is `--config` and `--set`).
    ///
    /// # Errors
    /// [`RunError::Config`] when `--out` holds no `config.toml`.
    pub fn resumed_config(&self) -> Result<Option<(String, String)>, RunError> {
        if !self.resume {
            return Ok(None);
        }
        let path = self.out.join(crate::checkpoint::CONFIG);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            RunError::Config(format!(
                "--resume: {} is not a run directory ({}: {e})",
                self.out.display(),
                path.display()
            ))
        })?;
        Ok(Some((text, path.display().to_string())))
    }
}

/// `command` with the binary's defaults: `--config` is `config` and `--track` is `track` in
/// every subcommand that has them.
pub fn with_defaults(
    command: clap::Command,
    config: &'static str,
    track: &'static str,
) -> clap::Command {
    let names: Vec<String> = command
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect();
    names.into_iter().fold(command, |command, name| {
        command.mut_subcommand(name, |sub| {
            let has = |id: &str| sub.get_arguments().any(|a| a.get_id() == id);
            let (has_config, has_track) = (has("config"), has("track"));
            let sub = if has_config {
                sub.mut_arg("config", |a| a.default_value(config).required(false))
            } else {
                sub
            };
            if has_track {
                sub.mut_arg("track", |a| a.default_value(track).required(false))
            } else {
                sub
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    #[derive(Subcommand, Debug)]
    enum Command {
        Train(TrainArgs),
        Eval(PolicyArgs),
        Export(ExportArgs),
    }

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        let matches = with_defaults(Cli::command(), "cpu", "austria").try_get_matches_from(args)?;
        Cli::from_arg_matches(&matches)
    }

    #[test]
    fn the_binarys_defaults_apply_and_configs_stack_in_order() {
        let Command::Train(t) = parse(&["x", "train", "--out", "r"]).unwrap().command else {
            panic!("not train")
        };
        assert_eq!(t.config.config, ["cpu"]);
        assert_eq!(t.track.track, "austria");
        let Command::Train(t) = parse(&[
            "x",
            "train",
            "--config",
            "dreamerv3",
            "cpu",
            "--set",
            "a.b=1",
            "--track",
            "columbia",
            "--out",
            "r",
            "--resume",
        ])
        .unwrap()
        .command
        else {
            panic!("not train")
        };
        assert_eq!(t.config.config, ["dreamerv3", "cpu"]);
        assert_eq!(t.track.track, "columbia");
        assert!(t.check_resume_flags().unwrap_err().contains("--set"));
        let Command::Eval(p) = parse(&["x", "eval", "--checkpoint", "c"]).unwrap().command else {
            panic!("not eval")
        };
        assert_eq!(p.track.track, "austria");
        assert!(
            parse(&["x", "export", "--checkpoint", "c"]).is_err(),
            "--out is required"
        );
        let help = with_defaults(Cli::command(), "cpu", "austria")
            .find_subcommand_mut("train")
            .unwrap()
            .render_help()
            .to_string();
        assert!(
            help.contains("[default: cpu]") && help.contains("[default: austria]"),
            "{help}"
        );
    }
}
