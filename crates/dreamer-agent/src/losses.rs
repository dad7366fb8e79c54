//! A loss as named terms, each weighted by a scale from the config, with a check that the terms
//! and the scales name the same keys (DreamerV3's agent writes its losses so: a dict of terms, a
//! dict of scales, and their weighted sum).
//!
//! The world model's terms are `image`, `reward`, `div` (the divergence, [`WorldModel`]'s docs
//! say which), `cont`; the actor's `actor/objective` and `actor/mean_reg`; the value's
//! `value/regress` and `value/slowreg`. `metrics.jsonl` logs each as `loss/<term>`
//! ([`eval::metric_names`]).
//!
//! [`WorldModel`]: crate::world_model::WorldModel

use std::collections::BTreeMap;
use std::fmt;

use nn::Var;

/// Each term's weight, by name.
pub type Scales = BTreeMap<&'static str, f32>;

/// The named terms of one loss, in the order they are summed.
///
/// A list, not a map sorted by name: f32 addition does not associate, so the order is part of
/// the numbers, and it is the order each loss was written in before it had named terms (the
/// numbers of runs trained then must come out again bit for bit).
#[derive(Clone)]
pub struct Terms<'t> {
    /// What the loss trains ("world model", "actor", "value"), for messages.
    pub module: &'static str,
    entries: Vec<(&'static str, Var<'t>)>,
}

/// A loss whose terms and scales do not name the same keys: a term the config gives no weight,
/// or a weight for a term the loss does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct ScaleKeysError {
    /// The loss ([`Terms::module`]).
    pub module: &'static str,
    /// Terms without a scale.
    pub missing: Vec<String>,
    /// Scales without a term.
    pub extra: Vec<String>,
}

impl fmt::Display for ScaleKeysError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the {} loss's terms and scales differ:", self.module)?;
        if !self.missing.is_empty() {
            write!(f, " no scale for {}", self.missing.join(", "))?;
        }
        if !self.extra.is_empty() {
            let sep = if self.missing.is_empty() { "" } else { ";" };
            write!(f, "{sep} a scale but no term for {}", self.extra.join(", "))?;
        }
        Ok(())
    }
}

/// Whether `terms` and the keys of `scales` are the same set; which differ if not.
///
/// # Errors
/// [`ScaleKeysError`] listing the terms without a scale and the scales without a term.
pub fn check_keys<'a>(
    module: &'static str,
    terms: impl IntoIterator<Item = &'a str>,
    scales: &Scales,
) -> Result<(), ScaleKeysError> {
    let terms: Vec<&str> = terms.into_iter().collect();
    let missing: Vec<String> = terms
        .iter()
        .filter(|t| !scales.contains_key(**t))
        .map(|t| t.to_string())
        .collect();
    let extra: Vec<String> = scales
        .keys()
        .filter(|k| !terms.contains(k))
        .map(|k| k.to_string())
        .collect();
    if missing.is_empty() && extra.is_empty() {
        Ok(())
    } else {
        Err(ScaleKeysError {
            module,
            missing,
            extra,
        })
    }
}

impl<'t> Terms<'t> {
    /// No terms yet, of the loss that trains `module`.
    pub fn new(module: &'static str) -> Self {
        Terms {
            module,
            entries: Vec::new(),
        }
    }

    /// Adds `term` as `name`, summed after the terms already there.
    ///
    /// # Panics
    /// If the loss already has a term `name` (a bug in the loss, not a config error).
    pub fn push(&mut self, name: &'static str, term: Var<'t>) {
        assert!(
            self.get(name).is_none(),
            "the {} loss has two terms `{name}`",
            self.module
        );
        self.entries.push((name, term));
    }

    /// The term `name`.
    pub fn get(&self, name: &str) -> Option<Var<'t>> {
        self.entries.iter().find(|(n, _)| *n == name).map(|e| e.1)
    }

    /// `(name, term)` in summation order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, Var<'t>)> + '_ {
        self.entries.iter().copied()
    }

    /// `Σ_k scale_k · term_k`, left to right in the order the terms were pushed.
    ///
    /// A scale of 1 multiplies too: `x·1` is exact in IEEE arithmetic, so a term written without
    /// a weight before keeps its value and gradient.
    ///
    /// # Errors
    /// [`ScaleKeysError`] when `scales` does not name exactly these terms (or there are none).
    pub fn total(&self, scales: &Scales) -> Result<Var<'t>, ScaleKeysError> {
        check_keys(self.module, self.entries.iter().map(|e| e.0), scales)?;
        let mut scaled = self.entries.iter().map(|&(name, term)| term * scales[name]);
        let first = scaled.next().ok_or_else(|| ScaleKeysError {
            module: self.module,
            missing: vec!["(no terms at all)".into()],
            extra: Vec::new(),
        })?;
        Ok(scaled.fold(first, |sum, t| sum + t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::{tape, Tensor};

    fn scales(pairs: &[(&'static str, f32)]) -> Scales {
        pairs.iter().copied().collect()
    }

    #[test]
    fn a_missing_or_extra_scale_is_a_named_error() {
        let t = tape();
        let mut terms = Terms::new("world model");
        terms.push("image", t.constant(Tensor::scalar(2.0)));
        terms.push("cont", t.constant(Tensor::scalar(3.0)));
        let err = terms
            .total(&scales(&[("image", 1.0)]))
            .err()
            .expect("keys differ");
        assert_eq!(err.missing, ["cont"]);
        assert!(err.extra.is_empty());
        assert_eq!(
            err.to_string(),
            "the world model loss's terms and scales differ: no scale for cont"
        );
        let err = terms
            .total(&scales(&[("image", 1.0), ("cont", 1.0), ("dyn", 0.5)]))
            .err()
            .expect("keys differ");
        assert_eq!(
            (err.missing.len(), err.extra.clone()),
            (0, vec!["dyn".into()])
        );
        let err = terms
            .total(&scales(&[("image", 1.0), ("rep", 0.1)]))
            .err()
            .expect("keys differ");
        assert_eq!(
            err.to_string(),
            "the world model loss's terms and scales differ: no scale for cont; a scale but no \
             term for rep"
        );
        assert!(Terms::new("actor").total(&Scales::new()).is_err());
    }

    #[test]
    fn the_total_weighs_each_term_and_sums_in_push_order() {
        let t = tape();
        let mut terms = Terms::new("world model");
        let c = |v: f32| t.constant(Tensor::scalar(v));
        terms.push("image", c(2.0));
        terms.push("reward", c(1.0));
        terms.push("cont", c(3.0));
        let s = scales(&[("image", 0.5), ("reward", 3.0), ("cont", 2.0)]);
        assert_eq!(terms.total(&s).unwrap().item(), 10.0);
        assert_eq!(terms.get("reward").map(|v| v.item()), Some(1.0));
        let names: Vec<&str> = terms.iter().map(|e| e.0).collect();
        assert_eq!(names, ["image", "reward", "cont"]);
        // (1e8 + 1) − 1e8 is 0 in f32; summed by name (cont, image, reward) it would be 1.
        let mut terms = Terms::new("world model");
        terms.push("image", c(1e8));
        terms.push("reward", c(1.0));
        terms.push("cont", c(-1e8));
        let ones = scales(&[("image", 1.0), ("reward", 1.0), ("cont", 1.0)]);
        assert_eq!(terms.total(&ones).unwrap().item(), 0.0);
    }

    #[test]
    #[should_panic(expected = "two terms `image`")]
    fn a_term_twice_is_a_bug() {
        let t = tape();
        let mut terms = Terms::new("world model");
        terms.push("image", t.constant(Tensor::scalar(1.0)));
        terms.push("image", t.constant(Tensor::scalar(1.0)));
    }
}
