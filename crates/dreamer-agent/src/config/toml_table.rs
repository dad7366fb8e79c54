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

/// The dotted key of the first NaN or infinite float under `table`.
pub(super) fn non_finite_key(table: &toml::Table, prefix: &str) -> Option<String> {
    eval::config_text::non_finite_key(table, prefix)
}

/// The message of a config error without its `config: ` prefix (for re-wrapping).
pub(super) fn strip_prefix(e: &AgentError) -> String {
    match e {
        AgentError::Config(m) => m.clone(),
        other => other.to_string(),
    }
}
