//! The environment's settings as Python passes them: parameters as JSON, the episode mode by name.

use racing_sim::{EnvParams, EpisodeMode};
use serde_json::{json, Value};

use crate::error::PyEnvError;

/// Parses `EnvParams` from JSON (the Python dict `params=`, serialised); `None` = defaults.
///
/// Absent fields keep their defaults, unknown ones are refused by name, and the values are
/// validated, so a typo never silently runs another experiment.
pub fn parse_params(json: Option<&str>) -> Result<EnvParams, PyEnvError> {
    let params: EnvParams = match json {
        None => EnvParams::default(),
        Some(text) => serde_json::from_str(text).map_err(|e| {
            let field = serde_json::from_str(text)
                .ok()
                .and_then(|doc| culprit(&doc))
                .map_or_else(String::new, |f| format!(".{f}"));
            PyEnvError::Argument(format!("params{field}: {}", without_position(&e)))
        })?,
    };
    params
        .validate()
        .map_err(|e| PyEnvError::Argument(format!("params: {e}")))?;
    Ok(params)
}

/// The field (`lidar.n_rays`) that makes `doc` fail to parse: serde_json's messages do not
/// say. Each field is tried alone (the others default), one level into the nested tables.
fn culprit(doc: &Value) -> Option<String> {
    let fails = |v: Value| serde_json::from_value::<EnvParams>(v).is_err();
    for (key, value) in doc.as_object()? {
        if !fails(json!({ key: value })) {
            continue;
        }
        for (inner, v) in value.as_object().into_iter().flatten() {
            if fails(json!({ key: { inner: v } })) {
                return Some(format!("{key}.{inner}"));
            }
        }
        return Some(key.clone());
    }
    None
}

/// serde_json's message without its " at line 1 column 17" (the JSON is not the user's text).
fn without_position(e: &serde_json::Error) -> String {
    let text = e.to_string();
    match text.rfind(" at line ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// `"train"` (random starts, the training time limit) or `"eval"` (pole position, the
/// evaluation limit).
pub fn parse_mode(mode: &str) -> Result<EpisodeMode, PyEnvError> {
    match mode {
        "train" => Ok(EpisodeMode::Train),
        "eval" => Ok(EpisodeMode::Eval),
        other => Err(PyEnvError::Argument(format!(
            "mode: expected \"train\" or \"eval\", got {other:?}"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absent_fields_keep_their_defaults() {
        let p = parse_params(Some(r#"{"action_repeat": 4, "lidar": {"noise": 0.0}}"#)).unwrap();
        assert_eq!(p.action_repeat, 4);
        assert_eq!(p.lidar.noise, 0.0);
        assert_eq!(p.lidar.n_rays, EnvParams::default().lidar.n_rays);
        assert_eq!(parse_params(None).unwrap(), EnvParams::default());
    }

    #[test]
    fn unknown_fields_bad_types_and_invalid_values_are_named() {
        let e = parse_params(Some(r#"{"action_repaet": 4}"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `action_repaet`"), "{e}");
        assert!(e.starts_with("params.action_repaet:"), "{e}");
        assert!(!e.contains("line 1"), "{e}");
        let e = parse_params(Some(r#"{"lidar": {"n_rays": "many"}}"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("invalid type"), "{e}");
        let e = parse_params(Some(r#"{"action_repeat": 0}"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("action_repeat"), "{e}");
    }

    #[test]
    fn modes_are_train_and_eval() {
        assert_eq!(parse_mode("train").unwrap(), EpisodeMode::Train);
        assert_eq!(parse_mode("eval").unwrap(), EpisodeMode::Eval);
        assert!(parse_mode("Train")
            .unwrap_err()
            .to_string()
            .contains("\"Train\""));
    }
}
