//! `cargo xtask tidy`: the checks that keep the tree tidy. `cargo fmt --check`, clippy with
//! warnings as errors, and every `cargo xtask ...` command line in the README's and `docs/`'s
//! code blocks still parsing with this binary's flag declarations (parsed only, never run), so
//! a renamed or removed flag cannot leave the docs behind.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};
use clap::Parser;

use crate::Xtask;

/// The flags of `cargo xtask tidy`.
#[derive(clap::Args, Debug)]
pub struct TidyFlags {
    /// Only check the docs' command lines; skip cargo fmt and clippy.
    #[arg(long)]
    docs_only: bool,
}

/// One documented command line that does not parse.
#[derive(Debug)]
struct DocFailure {
    /// `file:line` of the command's first line.
    place: String,
    /// The command line, its continuation lines joined.
    command: String,
    /// clap's error.
    error: String,
}

/// Runs the checks; fails naming every one that failed.
pub fn run(flags: &TidyFlags) -> anyhow::Result<()> {
    let root = workspace_root();
    let mut failed = Vec::new();
    if !flags.docs_only {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let checks: [&[&str]; 2] = [
            &["fmt", "--all", "--", "--check"],
            &[
                "clippy",
                "--workspace",
                "--all-targets",
                "--",
                "-D",
                "warnings",
            ],
        ];
        for args in checks {
            let status = Command::new(&cargo)
                .args(args)
                .current_dir(&root)
                .status()
                .with_context(|| format!("running cargo {}", args.join(" ")))?;
            if !status.success() {
                failed.push(format!("cargo {}", args.join(" ")));
            }
        }
    }
    let docs = doc_failures(&root)?;
    for f in &docs {
        eprintln!("{}: `{}` does not parse:\n{}", f.place, f.command, f.error);
    }
    if !docs.is_empty() {
        failed.push(format!(
            "{} documented cargo xtask command lines",
            docs.len()
        ));
    }
    if !failed.is_empty() {
        bail!("tidy failed: {}", failed.join("; "));
    }
    eprintln!("tidy: ok");
    Ok(())
}

/// The workspace root: xtask's manifest lives one level below it.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The documented command lines of `README.md` and `docs/*.md` under `root` that do not parse.
fn doc_failures(root: &Path) -> anyhow::Result<Vec<DocFailure>> {
    let mut files = vec![root.join("README.md")];
    let docs = root.join("docs");
    let entries =
        std::fs::read_dir(&docs).with_context(|| format!("listing {}", docs.display()))?;
    let mut pages: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    files.extend(pages);
    let mut failures = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let label = path
            .strip_prefix(root)
            .unwrap_or(&path)
            .display()
            .to_string();
        failures.extend(check_markdown(&label, &text));
    }
    Ok(failures)
}

/// The command lines of `text` (a Markdown file called `label`) that do not parse.
fn check_markdown(label: &str, text: &str) -> Vec<DocFailure> {
    let mut failures = Vec::new();
    for (line, command) in xtask_command_lines(text) {
        let words = shell_words(&command);
        if let Err(e) = Xtask::try_parse_from(&words) {
            // A documented `--help` is a command line that works.
            if !matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ) {
                failures.push(DocFailure {
                    place: format!("{label}:{line}"),
                    command,
                    error: e.render().to_string(),
                });
            }
        }
    }
    failures
}

/// `(line number, command)` of every line in a fenced code block of `text` that starts with
/// `cargo xtask`, with the lines it continues onto (trailing `\`) joined.
fn xtask_command_lines(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    let mut in_block = false;
    let mut lines = text.lines().enumerate();
    while let Some((idx, line)) = lines.next() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("```") {
            in_block = !in_block;
            continue;
        }
        if !in_block || !trimmed.starts_with("cargo xtask") {
            continue;
        }
        let mut command = trimmed.to_string();
        while let Some(head) = command.strip_suffix('\\') {
            command = head.to_string();
            match lines.next() {
                Some((_, next)) => command.push_str(next),
                None => break,
            }
        }
        found.push((idx + 1, command));
    }
    found
}

/// `command` split into words as a POSIX shell would for these docs: quotes group and are
/// removed, a backslash escapes one character, and a `#` starting a word or an unquoted `|`,
/// `;`, `&`, `<` or `>` ends the command (a comment, a pipe, a redirection). `cargo xtask`
/// becomes the one program name clap expects.
fn shell_words(command: &str) -> Vec<String> {
    let mut words: Vec<String> = Vec::new();
    let mut word: Option<String> = None;
    let mut quote: Option<char> = None;
    let mut chars = command.chars();
    while let Some(c) = chars.next() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some('"'), '\\') => {
                let escaped = chars.next().unwrap_or('\\');
                word.get_or_insert_with(String::new).push(escaped);
            }
            (Some(_), c) => word.get_or_insert_with(String::new).push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                word.get_or_insert_with(String::new);
            }
            (None, '\\') => {
                if let Some(escaped) = chars.next() {
                    word.get_or_insert_with(String::new).push(escaped);
                }
            }
            (None, '#') if word.is_none() => break,
            (None, '|' | ';' | '&' | '<' | '>') => break,
            (None, c) if c.is_whitespace() => words.extend(word.take()),
            (None, c) => word.get_or_insert_with(String::new).push(c),
        }
    }
    words.extend(word);
    // `cargo xtask` is the binary's name; clap takes the first word as it.
    match words.as_slice() {
        [cargo, xtask, ..] if cargo == "cargo" && xtask == "xtask" => {
            words.splice(0..2, ["cargo xtask".to_string()]);
        }
        _ => {}
    }
    words
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn shell_words_follow_quotes_comments_and_pipes() {
        let words =
            shell_words(r#"cargo xtask ablate --only "track=austria,input=a|b" --x 'q r' # c"#);
        assert_eq!(
            words,
            [
                "cargo xtask",
                "ablate",
                "--only",
                "track=austria,input=a|b",
                "--x",
                "q r"
            ]
        );
        assert_eq!(
            shell_words("cargo xtask tracks --json | jq . > out.json"),
            ["cargo xtask", "tracks", "--json"]
        );
        assert_eq!(
            shell_words(r"cargo xtask race --out a\ b"),
            ["cargo xtask", "race", "--out", "a b"]
        );
    }

    #[test]
    fn command_lines_are_taken_from_code_blocks_and_joined() {
        let text = "cargo xtask prose --not-code\n```sh\n  cargo xtask race \\\n    --seed 3\n# cargo xtask commented\ncargo test\n```\ncargo xtask after --block\n";
        assert_eq!(
            xtask_command_lines(text),
            [(3, "cargo xtask race     --seed 3".to_string())]
        );
    }

    #[test]
    fn a_drifted_command_line_is_named_with_its_place_and_error() {
        let text = "# t\n\n```sh\ncargo xtask tracks --json\ncargo xtask soak --kills 3 --help\ncargo xtask race --laps 3\ncargo xtask table5 --budget many\n```\n";
        let failures = check_markdown("docs/t.md", text);
        let places: Vec<&str> = failures.iter().map(|f| f.place.as_str()).collect();
        assert_eq!(places, ["docs/t.md:6", "docs/t.md:7"]);
        assert!(failures[0].error.contains("--laps"), "{:?}", failures[0]);
        assert!(failures[1].error.contains("--budget"), "{:?}", failures[1]);
    }

    /// The docs check itself, on this repository: every documented command line parses.
    #[test]
    fn every_documented_command_line_parses() {
        let failures = doc_failures(&workspace_root()).unwrap();
        assert!(failures.is_empty(), "{failures:#?}");
    }
}
