//! The argument blocks every learner's binary shares (`dreamer`, `model-free`): declared once,
//! flattened into each binary's subcommands, so their flags cannot drift apart. A binary's own
//! defaults (its preset, its track) are set on the parsed command with [`with_defaults`], so
//! `--help` shows them.

use std::path::PathBuf;

use clap::Args;

/// `--config` and `--set`: what the run is.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct ConfigArgs {
    /// Presets or TOML files, applied in order (`--config dreamerv3 cpu`), each after the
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

/// `export`'s arguments.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct ExportArgs {
    /// A run directory (its newest checkpoint) or a checkpoint folder.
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
