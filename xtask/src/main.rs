//! `cargo xtask <task>`: the project's entry points beside `cargo test`.
//!
//! One binary, one module per task, a `match` over the task name.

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
mod tracks;
mod tune;

const USAGE: &str = "\
usage: cargo xtask <task> [options]

tasks:
  tracks [--json]                               length, min width, min radius of every track
  race [--track NAME|PATH] [--start X,Y,YAW] [--out DIR] [--seed N]
                                                follow-the-gap evaluation race -> mcap + PNG + summary
  encode --track NAME|PATH --pose X,Y,YAW --out DIR  PNGs of the three LiDAR encodings at one pose
  classical [--json] [--out FILE] [--tracks NAME|PATH,...] [--start X,Y,YAW]
                                                every classical controller on the three tracks (40 s, grid start)
  params [--cell gru|ls3c] [--latent gaussian|categorical] [--obs lidar|image] [--json]
                                                parameter count of every RSSM module
  table5 [--tracks NAME|PATH,...] [--budget STEPS] [--only FAMILIES] [--episodes N] [--out-dir DIR] [--ablate-dir DIR]
         [--runs-dir DIR] [--model-free-dir DIR] [--train-dir DIR] [--jobs N] [--threads N] [--reference] [--dry-run]
                                                Table 5: the paper's numbers beside ours
  ablate [--tracks NAME|PATH,...] [--only FILTER] [--budget STEPS] [--seeds N] [--config cpu|paper|PATH] [--jobs N]
         [--out DIR] [--dry-run] [--report] [--executor local|slurm] [--slurm-cpus N]
         [--slurm-mem M] [--slurm-time T] [--slurm-partition P] [--no-wait]
                                                the paper's ablations (Figures 4-6) as dreamer runs
  learn-check [--track NAME|PATH] [--steps N] [--seed N] [--config cpu|PATH] [--set K=V]...
              [--pass P] [--hold F] [--threads N] [--out DIR]
                                                a short dreamer run: does the agent learn? (PASS/FAIL;
                                                30,000 agent steps on 1 thread by default)
  tune ppo|sac|d4pg|mpo --track NAME|PATH [--start X,Y,YAW] --trials N [--steps TOTAL] [--rungs K]
       [--evals-per-rung E] [--seed S] [--startup M] [--out DIR] [--bin PATH] [--threads N] [--dry-run]
                                                hyperparameter search of a model-free baseline
                                                (random search, median pruning; resumable)
  soak [--kills N] [--steps N] [--config debug|PATH] [--out DIR]
                                                SIGKILL a training run N times, resume, compare (crash safety)
  fidelity fit|responses|scans [--data FILE] [--preset racecar_gym|f1tenth_gym] [--set KEY=VALUE]...
                                                the car against racecar_gym's recorded responses
                                                (fit: identify the racecar_gym preset; docs/fidelity.md)
  bench sim [--json]                            simulator speed (steps/s, scan cost, VecEnv)
  bench encode [--json]                         LiDAR encoding speed (runs lidar-encode's bench)
  bench nn [full|rssm] [--json]                 world-model step speed beside PyTorch's workload (nn's bench)
  bench mlp                                     acting latency of a 4x400 ELU MLP on one input
  bench rssm [--json]                           RSSM observe fwd+bwd, GRU vs LS3C
";

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(task) = args.first() else {
        print!("{USAGE}");
        return Ok(());
    };
    let rest = &args[1..];
    if rest.iter().any(|a| a == "--help" || a == "-h") {
        if let Some(lines) = task_usage(task) {
            print!("usage: cargo xtask\n{lines}");
            return Ok(());
        }
    }
    match task.as_str() {
        "tracks" => tracks::run(rest),
        "race" => race::run(rest),
        "encode" => encode::run(rest),
        "bench" => bench::run(rest),
        "classical" => classical::run(rest),
        "params" => params::run(rest),
        "table5" => table5::run(rest),
        "ablate" => ablate::run(rest),
        "learn-check" => learn_check::run(rest),
        "soak" => soak::run(rest),
        "fidelity" => fidelity::run(rest),
        "tune" => tune::run(rest),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        other => anyhow::bail!("unknown task `{other}`\n\n{USAGE}"),
    }
}

/// The lines of [`USAGE`] that describe `task` (every entry of it, e.g. all `bench` ones), or
/// `None` for a name that is not a task.
fn task_usage(task: &str) -> Option<String> {
    let mut out = String::new();
    let mut inside = false;
    for line in USAGE.lines().skip_while(|l| *l != "tasks:").skip(1) {
        let entry = line.strip_prefix("  ").filter(|l| !l.starts_with(' '));
        if let Some(entry) = entry {
            inside = entry.split_whitespace().next() == Some(task);
        }
        if inside {
            out.push_str(line);
            out.push('\n');
        }
    }
    (!out.is_empty()).then_some(out)
}

#[cfg(test)]
mod test {
    use super::task_usage;

    #[test]
    fn help_of_a_task_is_its_usage_entries_with_their_continuation_lines() {
        let table5 = task_usage("table5").unwrap();
        assert!(table5.starts_with("  table5 [--tracks"), "{table5}");
        assert!(table5.contains("--dry-run"));
        assert!(table5.contains("Table 5: the paper's numbers beside ours"));
        assert!(!table5.contains("  ablate ["), "{table5}");
        let bench = task_usage("bench").unwrap();
        assert_eq!(bench.lines().count(), 5, "{bench}");
        assert!(task_usage("no-such-task").is_none());
    }
}
