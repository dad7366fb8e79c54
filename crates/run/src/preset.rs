//! Stacked configuration sources, as dreamerv3's `--configs a b` applies its presets in order.
//!
//! A source is a preset's name or a TOML file's path. A source may start from others with a
//! top-level `base = ["a", "b"]`: those are applied first, in order, then its own keys. Sources
//! given together (`--config dreamerv3 cpu`) are applied in order the same way, then the
//! `--set key=value` overrides. Tables merge key by key; any other value (numbers, strings,
//! arrays) is replaced whole. A `base` entry that is not a preset is a path, relative to the file
//! that names it.

use std::path::{Path, PathBuf};

use crate::RunError;

/// A preset: its name and its TOML text.
pub type Preset = (&'static str, &'static str);

/// The top-level key naming the sources a source starts from.
pub const BASE: &str = "base";

/// A stack of sources resolved into one table.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// The merged table, without `base` keys.
    pub table: toml::Table,
    /// The sources for messages: `preset \`cpu\``, a path, joined with ` + `, then the overrides.
    pub origin: String,
}

/// The sources `sources` (names of `presets` or file paths) merged in order, each after its
/// `base`, then `overrides` (`section.key=value`) applied.
///
/// # Errors
/// [`RunError::Config`] naming the unknown source, the unreadable or malformed file, a `base`
/// that is not a list of names, a cycle of bases, or the malformed override.
pub fn resolve(
    presets: &[Preset],
    sources: &[String],
    overrides: &[String],
) -> Result<Resolved, RunError> {
    if sources.is_empty() {
        return Err(RunError::Config(
            "no configuration given: name a preset or a TOML file".into(),
        ));
    }
    let mut table = toml::Table::new();
    let mut origins = Vec::new();
    for source in sources {
        let loaded = load(presets, source, None, &mut Vec::new())?;
        merge(&mut table, loaded.table);
        origins.push(loaded.origin);
    }
    let mut origin = origins.join(" + ");
    apply_overrides(&mut table, overrides)?;
    if !overrides.is_empty() {
        origin = format!("{origin} with --set {}", overrides.join(" "));
    }
    Ok(Resolved { table, origin })
}

/// `text` (read from `origin`) with its `base` sources applied beneath it, relative paths taken
/// from `dir`.
///
/// # Errors
/// As [`resolve`].
pub fn resolve_text(
    presets: &[Preset],
    text: &str,
    origin: &str,
    dir: Option<&Path>,
) -> Result<toml::Table, RunError> {
    let own = parse(text, origin)?;
    with_bases(presets, own, origin, dir, &mut vec![origin.to_string()])
}

/// Applies `overrides` (`a.b=value`) to `table` in order.
///
/// # Errors
/// [`RunError::Config`] naming the malformed override.
pub fn apply_overrides(table: &mut toml::Table, overrides: &[String]) -> Result<(), RunError> {
    for o in overrides {
        eval::config_text::apply_override(table, o).map_err(RunError::Config)?;
    }
    Ok(())
}

/// Merges `from` over `into`: tables key by key, everything else replaced.
pub fn merge(into: &mut toml::Table, from: toml::Table) {
    for (key, value) in from {
        match (into.get_mut(&key), value) {
            (Some(toml::Value::Table(mine)), toml::Value::Table(theirs)) => merge(mine, theirs),
            (_, value) => {
                into.insert(key, value);
            }
        }
    }
}

struct Loaded {
    table: toml::Table,
    origin: String,
}

/// One source and its bases. `chain` holds the sources being resolved above it (cycles).
fn load(
    presets: &[Preset],
    source: &str,
    relative_to: Option<&Path>,
    chain: &mut Vec<String>,
) -> Result<Loaded, RunError> {
    let (origin, text, dir) = match presets.iter().find(|(name, _)| *name == source) {
        Some((name, text)) => (format!("preset `{name}`"), (*text).to_string(), None),
        None => {
            let path = match relative_to {
                Some(dir) if Path::new(source).is_relative() => dir.join(source),
                _ => PathBuf::from(source),
            };
            if path.extension().is_none() && !path.exists() {
                let names: Vec<&str> = presets.iter().map(|(n, _)| *n).collect();
                return Err(RunError::Config(format!(
                    "`{source}` is neither a preset ({}) nor a file",
                    names.join(", ")
                )));
            }
            let text = std::fs::read_to_string(&path).map_err(|e| {
                RunError::Config(format!("cannot read config {}: {e}", path.display()))
            })?;
            let dir = path.parent().map(Path::to_path_buf);
            (path.display().to_string(), text, dir)
        }
    };
    if chain.contains(&origin) {
        chain.push(origin);
        return Err(RunError::Config(format!(
            "configs that start from each other: {}",
            chain.join(" -> ")
        )));
    }
    chain.push(origin.clone());
    let own = parse(&text, &origin)?;
    let table = with_bases(presets, own, &origin, dir.as_deref(), chain)?;
    chain.pop();
    Ok(Loaded { table, origin })
}

fn with_bases(
    presets: &[Preset],
    mut own: toml::Table,
    origin: &str,
    dir: Option<&Path>,
    chain: &mut Vec<String>,
) -> Result<toml::Table, RunError> {
    let bases = match own.remove(BASE) {
        None => Vec::new(),
        Some(toml::Value::String(s)) => vec![s],
        Some(toml::Value::Array(items)) => items
            .into_iter()
            .map(|v| match v {
                toml::Value::String(s) => Ok(s),
                other => Err(RunError::Config(format!(
                    "{origin}: `{BASE}` lists config names, not {other}"
                ))),
            })
            .collect::<Result<_, _>>()?,
        Some(other) => {
            return Err(RunError::Config(format!(
                "{origin}: `{BASE}` is a list of config names, not {other}"
            )))
        }
    };
    let mut table = toml::Table::new();
    for base in &bases {
        let loaded = load(presets, base, dir, chain).map_err(|e| match e {
            RunError::Config(m) if !m.starts_with("configs that start") => {
                RunError::Config(format!("{origin}: base `{base}`: {m}"))
            }
            other => other,
        })?;
        merge(&mut table, loaded.table);
    }
    merge(&mut table, own);
    Ok(table)
}

fn parse(text: &str, origin: &str) -> Result<toml::Table, RunError> {
    text.parse::<toml::Table>()
        .map_err(|e| RunError::Config(format!("{origin}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRESETS: [Preset; 4] = [
        (
            "big",
            "[model]\nunits = 512\ndepth = 4\n[train]\nlr = 1e-4\n",
        ),
        ("small", "[model]\nunits = 64\n[train]\nbatch = 8\n"),
        ("both", "base = [\"big\", \"small\"]\n[train]\nlr = 3e-4\n"),
        ("loop", "base = \"loop\"\n"),
    ];

    fn strings(s: &[&str]) -> Vec<String> {
        s.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn sources_apply_in_order_tables_merge_and_values_replace() {
        let r = resolve(&PRESETS, &strings(&["big", "small"]), &[]).unwrap();
        assert_eq!(r.table["model"]["units"].as_integer(), Some(64));
        assert_eq!(r.table["model"]["depth"].as_integer(), Some(4));
        assert_eq!(r.table["train"]["lr"].as_float(), Some(1e-4));
        assert_eq!(r.table["train"]["batch"].as_integer(), Some(8));
        assert_eq!(r.origin, "preset `big` + preset `small`");
        let r = resolve(&PRESETS, &strings(&["small", "big"]), &[]).unwrap();
        assert_eq!(r.table["model"]["units"].as_integer(), Some(512));
    }

    #[test]
    fn a_base_applies_beneath_the_source_and_overrides_come_last() {
        let r = resolve(&PRESETS, &strings(&["both"]), &strings(&["model.depth=2"])).unwrap();
        assert_eq!(r.table["model"]["units"].as_integer(), Some(64));
        assert_eq!(r.table["model"]["depth"].as_integer(), Some(2));
        assert_eq!(r.table["train"]["lr"].as_float(), Some(3e-4));
        assert!(!r.table.contains_key(BASE));
        assert_eq!(r.origin, "preset `both` with --set model.depth=2");
        // The same as naming its bases and then itself.
        let flat = resolve(&PRESETS, &strings(&["big", "small", "both"]), &[]).unwrap();
        let r = resolve(&PRESETS, &strings(&["both"]), &[]).unwrap();
        assert_eq!(flat.table, r.table);
    }

    #[test]
    fn files_name_bases_by_preset_or_by_a_path_relative_to_themselves() {
        let dir = std::env::temp_dir().join(format!("run-preset-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(
            dir.join("sub/mine.toml"),
            "base = [\"small\", \"tweak.toml\"]\n",
        )
        .unwrap();
        std::fs::write(dir.join("sub/tweak.toml"), "[train]\nbatch = 32\n").unwrap();
        let path = dir.join("sub/mine.toml").display().to_string();
        let r = resolve(&PRESETS, std::slice::from_ref(&path), &[]).unwrap();
        assert_eq!(r.table["model"]["units"].as_integer(), Some(64));
        assert_eq!(r.table["train"]["batch"].as_integer(), Some(32));
        assert_eq!(r.origin, path);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unknown_sources_cycles_and_bad_bases_are_named() {
        let e = resolve(&PRESETS, &strings(&["huge"]), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`huge` is neither a preset (big, small, both, loop)"),
            "{e}"
        );
        let e = resolve(&PRESETS, &strings(&["loop"]), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("preset `loop` -> preset `loop`"), "{e}");
        let bad: [Preset; 1] = [("bad", "base = [1]\n")];
        let e = resolve(&bad, &strings(&["bad"]), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("preset `bad`: `base` lists config names"), "{e}");
        let missing: [Preset; 1] = [("m", "base = [\"nope\"]\n")];
        let e = resolve(&missing, &strings(&["m"]), &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("preset `m`: base `nope`: `nope` is neither"),
            "{e}"
        );
        let e = resolve(&PRESETS, &[], &[]).unwrap_err().to_string();
        assert!(e.contains("no configuration given"), "{e}");
        let e = resolve(&PRESETS, &strings(&["big"]), &strings(&["lr"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("key=value"), "{e}");
    }
}
