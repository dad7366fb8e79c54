//! The flags of `cargo xtask ablate`, declared once: `main` parses them, and `--help` prints
//! these docs.

use std::path::PathBuf;

/// Where the sweep's runs are trained.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Executor {
    /// `dreamer train` processes on this machine, `--jobs` at once.
    Local,
    /// One sbatch array job, a task per run.
    Slurm,
}

/// The flags of `cargo xtask ablate`.
#[derive(clap::Args, Debug)]
pub struct AblateFlags {
    /// The tracks, comma-separated: shipped names or user maps (`racing_track::TrackSource`)
    /// [default: the paper's three].
    #[arg(long, value_name = "NAME|PATH,...")]
    pub tracks: Option<String>,
    /// The start pose on a ROS map of `--tracks`.
    #[arg(long, value_name = "X,Y,YAW")]
    pub start: Option<String>,
    /// Which runs: `figure4|figure5|figure6` and/or `key=value[|value]` over input, cell,
    /// divergence, track, seed, comma-separated [default: the whole grid].
    #[arg(long, value_name = "FILTER")]
    pub only: Option<String>,
    /// Agent steps per run [default: the config's].
    #[arg(long, value_name = "STEPS")]
    pub budget: Option<u64>,
    /// Seeds per grid point.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seeds: u64,
    /// `cpu` or `paper` (`experiments/configs/<name>.toml`) or a config file.
    #[arg(long, value_name = "cpu|paper|PATH", default_value = "cpu")]
    pub config: String,
    /// Local runs at once.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs: usize,
    /// Threads per local run [default: the cores divided by --jobs].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Where the runs and the report go.
    #[arg(long, value_name = "DIR", default_value = "experiments/results/ablate")]
    pub out: PathBuf,
    /// Print the plan and its estimated wall time; run and write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Only rewrite the report of the runs there are.
    #[arg(long)]
    pub report: bool,
    /// Train nothing: write made-up run directories (marked `SYNTHETIC`) and their report, to
    /// show the report's layout.
    #[arg(long)]
    pub demo: bool,
    /// Where the runs train.
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    /// Slurm: `--cpus-per-task`, also each run's threads [default: 4].
    #[arg(long, value_name = "N")]
    pub slurm_cpus: Option<usize>,
    /// Slurm: `--mem` [default: 8G].
    #[arg(long, value_name = "M")]
    pub slurm_mem: Option<String>,
    /// Slurm: `--time` [default: 48:00:00].
    #[arg(long, value_name = "T")]
    pub slurm_time: Option<String>,
    /// Slurm: `--partition` [default: the cluster's].
    #[arg(long, value_name = "P")]
    pub slurm_partition: Option<String>,
    /// Slurm: seconds between polls of the job.
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0)]
    pub slurm_poll: f64,
    /// Slurm: submit and return; `--report` once the job is finished.
    #[arg(long)]
    pub no_wait: bool,
}
