//! Where a record came from: the git commit, the command line, the working directory and the
//! time, stamped into every run directory and results file so that a number can be traced back
//! to the code and the invocation that produced it.

use serde::{Deserialize, Serialize};

/// The origin of a record, captured when the record is written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The command line, program first.
    pub argv: Vec<String>,
    /// The working directory the command ran in (relative paths in `argv` are relative to it).
    pub cwd: String,
    /// `git rev-parse HEAD` of the working directory, or `"unknown"` outside a git checkout.
    pub git_commit: String,
    /// Whether tracked files differed from that commit.
    pub git_dirty: bool,
    /// Seconds since the Unix epoch.
    pub unix_time: u64,
}

impl Provenance {
    /// This process's command line, directory, commit and time.
    pub fn capture() -> Self {
        Provenance {
            argv: std::env::args().collect(),
            cwd: std::env::current_dir()
                .map(|d| d.display().to_string())
                .unwrap_or_default(),
            git_commit: git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into()),
            git_dirty: git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty()),
            unix_time: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }
}

impl std::fmt::Display for Provenance {
    /// One line for the foot of a results file: the command line and the commit it ran at.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let program = self.argv.first().map_or("", |p| {
            std::path::Path::new(p)
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or(p)
        });
        let args = self
            .argv
            .iter()
            .skip(1)
            .cloned()
            .collect::<Vec<_>>()
            .join(" ");
        write!(
            f,
            "Made by `{program} {args}` at commit {}{} (unix time {}).",
            self.git_commit,
            if self.git_dirty {
                " with uncommitted changes"
            } else {
                ""
            },
            self.unix_time
        )
    }
}

/// A git command's trimmed output, `None` where git is missing or fails.
fn git(args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capture_names_this_process_and_a_commit_inside_the_repository() {
        let p = Provenance::capture();
        assert!(!p.argv.is_empty() && !p.cwd.is_empty() && p.unix_time > 1_600_000_000);
        // Tests run inside the repository's checkout (or an exported tree without git).
        assert!(
            p.git_commit == "unknown" || p.git_commit.len() == 40,
            "{}",
            p.git_commit
        );
        let line = p.to_string();
        assert!(
            line.starts_with("Made by `") && line.contains(&p.git_commit),
            "{line}"
        );
    }
}
