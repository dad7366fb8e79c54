//! `cargo xtask soak`: crash safety, proven: `dreamer soak` (see its docs) on a release build,
//! 20 SIGKILLs by default. Not part of CI (about a minute); `crates/dreamer-agent/tests/soak.rs`
//! runs a short variant in the tests.

use std::process::Command;

use anyhow::{bail, Context};

/// The flags of `cargo xtask soak`; all but `--out` go to `dreamer soak` as given, unset ones
/// take its defaults.
#[derive(clap::Args, Debug)]
pub struct SoakFlags {
    /// SIGKILLs of the training run [dreamer soak's default: 20].
    #[arg(long, value_name = "N")]
    kills: Option<String>,
    /// Agent steps of the run.
    #[arg(long, value_name = "N")]
    steps: Option<String>,
    /// The run's seed.
    #[arg(long, value_name = "N")]
    seed: Option<String>,
    /// The config preset or file [dreamer soak's default: debug].
    #[arg(long, value_name = "debug|PATH")]
    config: Option<String>,
    /// The track: a shipped name or a path.
    #[arg(long, value_name = "NAME|PATH")]
    track: Option<String>,
    /// The output directory [default: runs/soak-<unix time>].
    #[arg(long, value_name = "DIR")]
    out: Option<String>,
    /// A config override, as in `dreamer train --set` (repeatable).
    #[arg(long, value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs `dreamer soak` on a release build.
pub fn run(flags: &SoakFlags) -> anyhow::Result<()> {
    let out = flags.out.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        format!("runs/soak-{t}")
    });
    let bin = crate::ablate::exec::dreamer_bin(true)?;
    let mut cmd = Command::new(&bin);
    cmd.args(["soak", "--out", &out]);
    let passed = [
        ("--kills", &flags.kills),
        ("--steps", &flags.steps),
        ("--seed", &flags.seed),
        ("--config", &flags.config),
        ("--track", &flags.track),
    ];
    for (flag, value) in passed {
        if let Some(v) = value {
            cmd.args([flag, v]);
        }
    }
    for s in &flags.set {
        cmd.args(["--set", s]);
    }
    let status = cmd
        .status()
        .with_context(|| format!("running {} soak", bin.display()))?;
    if !status.success() {
        bail!("soak failed ({status}); the runs are in {out}");
    }
    Ok(())
}
