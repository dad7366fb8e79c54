//! `cargo xtask <task>`: the project's entry points beside `cargo test`.
//!
//! One binary, one module per task, one `match` over the task. Each task's flags are declared once,
//! as a clap struct in its module, so `cargo xtask --help` and `cargo xtask TASK --help` are
//! generated from the same declarations that parse the command line.

mod ablate;
mod bench;
mod classical;
mod cli;
mod encode;
mod fidelity;
mod figure7;
mod image;
mod learn_check;
mod params;
mod race;
mod records;
mod soak;
mod table5;
mod table5_train;
mod tidy;
mod tracks;
mod tune;

use clap::{CommandFactory, Parser, Subcommand};

/// The project's tasks beside `cargo test`: races, tables, sweeps, benchmarks, checks.
#[derive(Parser, Debug)]
#[command(name = "cargo xtask", bin_name = "cargo xtask")]
pub struct Xtask {
    /// The task; without one, this help.
    #[command(subcommand)]
    task: Option<Task>,
}

/// One task of `cargo xtask`, with its flags.
#[derive(Subcommand, Debug)]
enum Task {
    /// Length, min width, min radius of every track.
    Tracks(tracks::TracksFlags),
    /// Follow-the-gap evaluation race -> mcap + PNG + summary.
    Race(race::RaceFlags),
    /// PNGs of the three LiDAR encodings at one pose.
    Encode(encode::EncodeFlags),
    /// Every classical controller on the three tracks (40 s, grid start).
    Classical(classical::ClassicalFlags),
    /// Parameter count of every RSSM module.
    Params(params::ParamsFlags),
    /// Table 5: the paper's numbers beside ours.
    Table5(table5::Table5Flags),
    /// The paper's ablations (Figures 4-6) as dreamer runs.
    Ablate(ablate::AblateFlags),
    /// A short dreamer run: does the agent learn? (PASS/FAIL; 30,000 agent steps on 1 thread by
    /// default).
    LearnCheck(learn_check::LearnCheckFlags),
    /// Hyperparameter search of a model-free baseline (random search, median pruning;
    /// resumable).
    Tune(tune::TuneFlags),
    /// SIGKILL a training run N times, resume, compare (crash safety).
    Soak(soak::SoakFlags),
    /// The car against racecar_gym's recorded responses (fit: identify the racecar_gym preset;
    /// docs/fidelity.md).
    Fidelity(fidelity::FidelityFlags),
    /// Speed figures of the simulator, the encodings and the networks.
    #[command(subcommand)]
    Bench(bench::Bench),
    /// Formatting, lints, and every `cargo xtask` command line of the docs still parsing.
    Tidy(tidy::TidyFlags),
}

fn main() -> anyhow::Result<()> {
    let Some(task) = Xtask::parse().task else {
        Xtask::command().print_help()?;
        return Ok(());
    };
    match task {
        Task::Tracks(flags) => tracks::run(&flags),
        Task::Race(flags) => race::run(&flags),
        Task::Encode(flags) => encode::run(&flags),
        Task::Classical(flags) => classical::run(&flags),
        Task::Params(flags) => params::run(&flags),
        Task::Table5(flags) => table5::run(&flags),
        Task::Ablate(flags) => ablate::run(&flags),
        Task::LearnCheck(flags) => learn_check::run(&flags),
        Task::Tune(flags) => tune::run(flags),
        Task::Soak(flags) => soak::run(&flags),
        Task::Fidelity(flags) => fidelity::run(&flags),
        Task::Bench(bench) => bench::run(&bench),
        Task::Tidy(flags) => tidy::run(&flags),
    }
}

#[cfg(test)]
mod test {
    use clap::{CommandFactory, Parser};

    use super::{ablate, bench, Task, Xtask};

    /// The help text of `cargo xtask TASK`, as `--help` prints it.
    fn help(task: &str) -> String {
        let mut command = Xtask::command();
        let sub = command
            .find_subcommand_mut(task)
            .unwrap_or_else(|| panic!("no task {task}"));
        sub.render_help().to_string()
    }

    #[test]
    fn the_command_line_declaration_is_consistent() {
        Xtask::command().debug_assert();
    }

    #[test]
    fn each_task_help_lists_the_flags_it_parses() {
        let classical = help("classical");
        assert!(
            classical.contains("--controllers <NAME,...>"),
            "{classical}"
        );
        let soak = help("soak");
        for flag in ["--seed <N>", "--track <NAME|PATH>", "--set <KEY=VALUE>"] {
            assert!(soak.contains(flag), "{flag} missing from\n{soak}");
        }
        let ablate = help("ablate");
        assert!(
            ablate.contains("[possible values: local, slurm]"),
            "{ablate}"
        );
        assert!(help("table5").contains("[default: experiments/results]"));
    }

    #[test]
    fn the_command_lines_of_scripts_and_ci_parse_to_their_flags() {
        let parse = |line: &str| Xtask::try_parse_from(line.split_whitespace());
        let Ok(Xtask {
            task: Some(Task::Ablate(a)),
        }) = parse("xtask ablate --budget 30000 --seeds 3 --jobs 2 --executor slurm --dry-run")
        else {
            panic!("ablate did not parse");
        };
        assert_eq!((a.budget, a.seeds, a.jobs), (Some(30000), 3, 2));
        assert!(a.dry_run && a.executor == ablate::Executor::Slurm);
        let Ok(Xtask {
            task: Some(Task::Bench(bench::Bench::Nn(_))),
        }) = parse("xtask bench nn full --json")
        else {
            panic!("bench nn did not take its example's arguments");
        };
        // `classical` has always taken `--track` for `--tracks`.
        assert!(parse("xtask classical --track austria,columbia").is_ok());
        let e = parse("xtask ablate --seeds many").unwrap_err().to_string();
        assert!(e.contains("'many' for '--seeds <N>'"), "{e}");
        let e = parse("xtask ablate --executor pbs")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--executor"), "{e}");
    }
}
