//! The TOML side of a config: parsing with the origin in messages, `--set` overrides,
//! derived and non-finite keys.

use super::DERIVED_KEYS;
use crate::AgentError;

/// Parses `text` as a TOML table, naming `origin` in the error.
pub(super) fn parse_table(text: &str, origin: &str) -> Result<toml::Table, AgentError> {
    text.parse()
        .map_err(|e| AgentError::Config(format!("{origin}: {e}")))
}

/// Refuses a derived key set in `table` (a file's, or one override's).
pub(super) fn refuse_derived(table: &toml::Table, origin: &str) -> Result<(), AgentError> {
    for key in DERIVED_KEYS {
        let (section, name) = key.split_once('.').expect("a dotted key");
        if table
            .get(section)
            .and_then(toml::Value::as_table)
            .is_some_and(|t| t.contains_key(name))
        {
            return Err(AgentError::Config(format!(
                "{origin}: `{key}` is derived from [model] when the model is built (the \
                 encoder's output size and the 2 actions) and cannot be set"
            )));
        }
    }
    Ok(())
}

/// The dotted key of the first NaN or infinite float under `value`.
pub(super) fn non_finite_key(table: &toml::Table, prefix: &str) -> Option<String> {
    table.iter().find_map(|(k, v)| {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some(key),
            toml::Value::Table(t) => non_finite_key(t, &key),
            toml::Value::Array(items) => items
                .iter()
                .any(|i| matches!(i, toml::Value::Float(f) if !f.is_finite()))
                .then_some(key),
            _ => None,
        }
    })
}

/// The message of a config error without its `config: ` prefix (for re-wrapping).
pub(super) fn strip_prefix(e: &AgentError) -> String {
    match e {
        AgentError::Config(m) => m.clone(),
        other => other.to_string(),
    }
}

/// Sets `a.b.c = value` in `table`, creating tables on the way.
pub(super) fn apply_override(table: &mut toml::Table, text: &str) -> Result<(), AgentError> {
    let (key, raw) = text.split_once('=').ok_or_else(|| {
        AgentError::Config(format!("override `{text}` is not of the form key=value"))
    })?;
    let (key, raw) = (key.trim(), raw.trim());
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(AgentError::Config(format!("override `{text}`: empty key")));
    }
    // A TOML value (`3`, `true`, `"x"`, `[1, 2]`), or else a bare string (`polarbarchart`).
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let mut here = table;
    for part in &parts[..parts.len() - 1] {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = entry.as_table_mut().ok_or_else(|| {
            AgentError::Config(format!("override `{text}`: `{part}` is not a table"))
        })?;
    }
    here.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}
