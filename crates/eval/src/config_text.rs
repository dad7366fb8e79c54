//! The TOML side of every run's config: `--set key=value` overrides and the non-finite check.
//!
//! A learner's config is a TOML overlay on its defaults; these helpers work on the parsed
//! [`toml::Table`] before it is read into the learner's typed config, so an override goes through
//! the same `deny_unknown_fields` check as a file. Errors are plain messages for the caller to
//! wrap in its own error type.

/// The dotted key of the first NaN or infinite float under `table` (keys prefixed with
/// `prefix`), if any: TOML accepts `nan` and `inf`, no hyperparameter does.
pub fn non_finite_key(table: &toml::Table, prefix: &str) -> Option<String> {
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

/// Sets `a.b.c = value` in `table` from the text `a.b.c=value`, creating tables on the way. The
/// value is read as TOML (`3`, `true`, `"x"`, `[1, 2]`), or else as a bare string (`ppo`).
///
/// # Errors
/// A message naming the override when it is not `key=value`, has an empty key part, or passes
/// through a key that is not a table.
pub fn apply_override(table: &mut toml::Table, text: &str) -> Result<(), String> {
    let (key, raw) = text
        .split_once('=')
        .ok_or_else(|| format!("override `{text}` is not of the form key=value"))?;
    let (key, raw) = (key.trim(), raw.trim());
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("override `{text}`: empty key"));
    }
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
        here = entry
            .as_table_mut()
            .ok_or_else(|| format!("override `{text}`: `{part}` is not a table"))?;
    }
    here.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_override_creates_tables_and_reads_toml_values() {
        let mut t = toml::Table::new();
        apply_override(&mut t, "ppo.lr = 3e-4").unwrap();
        apply_override(&mut t, "algo=sac").unwrap();
        assert_eq!(t["ppo"]["lr"].as_float(), Some(3e-4));
        assert_eq!(t["algo"].as_str(), Some("sac"));
        assert!(apply_override(&mut t, "algo.x=1")
            .unwrap_err()
            .contains("not a table"));
        assert!(apply_override(&mut t, "ppo..lr=1")
            .unwrap_err()
            .contains("empty key"));
        assert!(apply_override(&mut t, "lr")
            .unwrap_err()
            .contains("key=value"));
    }

    #[test]
    fn non_finite_values_are_found_by_their_dotted_key() {
        let t: toml::Table = "a = 1.0\n[b]\nc = [1.0, nan]\n".parse().unwrap();
        assert_eq!(non_finite_key(&t, ""), Some("b.c".into()));
        let ok: toml::Table = "a = 1.0\n".parse().unwrap();
        assert_eq!(non_finite_key(&ok, ""), None);
    }
}
