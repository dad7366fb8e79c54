//! `cargo xtask soak [--kills N] [--steps N] [--seed N] [--config debug|PATH] [--out DIR]`:
//! crash safety, proven: `dreamer soak` (see its docs) on a release build, 20 SIGKILLs by
//! default. Not part of CI (about a minute); `crates/dreamer-agent/tests/soak.rs` runs a short
//! variant in the tests.

use std::process::Command;

use anyhow::{bail, Context};

use crate::cli::Flags;

pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(
        args,
        &["kills", "steps", "seed", "config", "track", "out", "set"],
        &[],
    )?;
    let out = flags.value("out").map_or_else(
        || {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            format!("runs/soak-{t}")
        },
        str::to_string,
    );
    let bin = crate::ablate::exec::dreamer_bin(true)?;
    let mut cmd = Command::new(&bin);
    cmd.args(["soak", "--out", &out]);
    for key in ["kills", "steps", "seed", "config", "track"] {
        if let Some(v) = flags.value(key) {
            cmd.args([format!("--{key}"), v.to_string()]);
        }
    }
    for s in flags.values("set") {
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
