//! Who made a run record: the commits, tree state and binaries of its `invocations.jsonl`, as
//! one short text for the tables that list runs (Table 5's sources).
//!
//! Both line shapes are read: the flat one (`git_commit`, `git_dirty`, `argv` at the top, what
//! `run::Invocation` writes) and the older nested one (the same keys under `provenance`).

use std::path::Path;

use serde_json::Value;

/// The provenance of the run in `dir`, e.g. `` `a15a54f` ``, `` `eeaa928`, dirty tree, binary
/// from /tmp `` or `no invocations.jsonl`. Each distinct commit is listed once, in order; a
/// binary outside the repository's `target/` or a copy of it is not flagged, one under `/tmp`
/// is (it cannot be traced to a build of the commit).
pub fn provenance_of(dir: &Path) -> String {
    let Ok(text) = std::fs::read_to_string(dir.join("invocations.jsonl")) else {
        return "no invocations.jsonl".into();
    };
    let (mut commits, mut dirty, mut tmp_binary, mut unreadable) = (Vec::new(), false, false, 0);
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let Ok(json) = serde_json::from_str::<Value>(line) else {
            unreadable += 1;
            continue;
        };
        let fields = json.get("provenance").unwrap_or(&json);
        let commit = fields
            .get("git_commit")
            .and_then(Value::as_str)
            .unwrap_or("unknown");
        let short: String = commit.chars().take(7).collect();
        if !commits.contains(&short) {
            commits.push(short);
        }
        dirty |= fields.get("git_dirty").and_then(Value::as_bool) == Some(true);
        tmp_binary |= fields
            .get("argv")
            .and_then(|a| a.get(0))
            .and_then(Value::as_str)
            .is_some_and(|bin| bin.starts_with("/tmp/"));
    }
    if commits.is_empty() {
        return "empty invocations.jsonl".into();
    }
    let mut s = commits
        .iter()
        .map(|c| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if dirty {
        s += ", dirty tree";
    }
    if tmp_binary {
        s += ", binary from /tmp";
    }
    if unreadable > 0 {
        s += &format!(", {unreadable} unreadable lines");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_and_nested_lines_are_summarised() {
        let dir = std::env::temp_dir().join(format!("xtask-provenance-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(provenance_of(&dir), "no invocations.jsonl");
        let clean = r#"{"argv":["/work/bin/dreamer-a15a54f","train"],"git_commit":"a15a54fc581ada7c93250977654d10ba47ea2713","git_dirty":false,"track":"austria","seed":0}"#;
        std::fs::write(dir.join("invocations.jsonl"), format!("{clean}\n{clean}\n")).unwrap();
        assert_eq!(provenance_of(&dir), "`a15a54f`");
        let nested = r#"{"provenance":{"argv":["/tmp/mf-bin2","train"],"git_commit":"eeaa928c242c7c28027fefa80679c7f8097cd5ad","git_dirty":true},"track":"austria","seed":0}"#;
        std::fs::write(
            dir.join("invocations.jsonl"),
            format!("{clean}\n{nested}\nnot json\n"),
        )
        .unwrap();
        assert_eq!(
            provenance_of(&dir),
            "`a15a54f`, `eeaa928`, dirty tree, binary from /tmp, 1 unreadable lines"
        );
        std::fs::write(dir.join("invocations.jsonl"), "\n").unwrap();
        assert_eq!(provenance_of(&dir), "empty invocations.jsonl");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
