//! The names of the training metrics in a `metrics.jsonl` line's `loss` map, old and new.
//!
//! Dreamer's metrics are named by kind: `loss/<term>` (a loss or one of its named terms),
//! `grad_norm/<module>` (a gradient norm before clipping) and `diag/<name>` (a diagnostic that
//! is not minimised). Records written before that carried bare names (`reward`, `pcont`, `div`,
//! `model_grad_norm`, `reward_ev`, ...), and committed results still do, so every reader looks a
//! metric up by its new name through [`metric`], which falls back to the old one.

use std::collections::BTreeMap;

/// The bare name `name` had before the prefixes, if it had one.
///
/// `loss/cont` was `pcont`, `diag/div` (the raw mean divergence) was `div`, `grad_norm/<m>` was
/// `<m>_grad_norm`, the totals `loss/model`, `loss/actor`, `loss/value` and the world model's
/// `loss/image`, `loss/reward` were the name without `loss/`, and every `diag/<x>` was `<x>`.
/// Terms new with the prefixes (`loss/div`, `loss/dyn`, `loss/rep`, `loss/actor/...`,
/// `loss/value/...`) have none: an old `div` was not `loss/div`.
pub fn old_metric_name(name: &str) -> Option<String> {
    if name == "loss/cont" {
        return Some("pcont".into());
    }
    if let Some(rest) = name.strip_prefix("loss/") {
        return ["model", "image", "reward", "actor", "value"]
            .contains(&rest)
            .then(|| rest.to_string());
    }
    if let Some(module) = name.strip_prefix("grad_norm/") {
        return Some(format!("{module}_grad_norm"));
    }
    name.strip_prefix("diag/").map(str::to_string)
}

/// The metric called `name` (a new name) in `losses`, or under its old name
/// ([`old_metric_name`]) in a line written before the rename.
pub fn metric<'a, V>(losses: &'a BTreeMap<String, V>, name: &str) -> Option<&'a V> {
    losses
        .get(name)
        .or_else(|| losses.get(&old_metric_name(name)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn losses(line: &str) -> BTreeMap<String, f32> {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        serde_json::from_value(v["loss"].clone()).unwrap()
    }

    #[test]
    fn new_names_read_old_and_new_lines_alike() {
        let old = losses(
            r#"{"step":10,"loss":{"model":5.0,"image":3.0,"reward":1.5,"pcont":0.25,"div":2.5,
            "actor":-1.0,"value":0.75,"return":4.0,"model_grad_norm":9.0,"reward_ev":0.5}}"#,
        );
        let new = losses(
            r#"{"step":10,"loss":{"loss/model":5.0,"loss/image":3.0,"loss/reward":1.5,
            "loss/cont":0.25,"diag/div":2.5,"loss/div":3.0,"loss/actor":-1.0,"loss/value":0.75,
            "diag/return":4.0,"grad_norm/model":9.0,"diag/reward_ev":0.5}}"#,
        );
        let names = [
            ("loss/model", 5.0),
            ("loss/image", 3.0),
            ("loss/reward", 1.5),
            ("loss/cont", 0.25),
            ("diag/div", 2.5),
            ("loss/actor", -1.0),
            ("loss/value", 0.75),
            ("diag/return", 4.0),
            ("grad_norm/model", 9.0),
            ("diag/reward_ev", 0.5),
        ];
        for (name, want) in names {
            assert_eq!(metric(&old, name), Some(&want), "{name} in the old line");
            assert_eq!(metric(&new, name), Some(&want), "{name} in the new line");
        }
        // The clamped divergence term is new: the old line's `div` is the raw mean, not it.
        assert_eq!(metric(&old, "loss/div"), None);
        assert_eq!(metric(&new, "loss/div"), Some(&3.0));
        assert_eq!(metric(&old, "loss/dyn"), None);
        assert_eq!(metric(&new, "grad_norm/actor"), None);
    }
}
