//! A tiny flag parser: `--name value` pairs and `--switch`es, with errors for unknown flags.

use std::sync::Arc;

use anyhow::{bail, Context};
use racing_sim::Track;

/// Parsed flags of one task.
pub struct Flags {
    values: Vec<(String, Option<String>)>,
}

impl Flags {
    /// Parses `args`; `with_value` lists flags that take a value, `switches` those that don't.
    pub fn parse(args: &[String], with_value: &[&str], switches: &[&str]) -> anyhow::Result<Self> {
        let mut values = Vec::new();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if let Some(name) = a.strip_prefix("--") {
                if with_value.contains(&name) {
                    let v = it
                        .next()
                        .with_context(|| format!("--{name} needs a value"))?;
                    values.push((name.to_string(), Some(v.clone())));
                } else if switches.contains(&name) {
                    values.push((name.to_string(), None));
                } else {
                    let mut known: Vec<String> =
                        with_value.iter().map(|f| format!("--{f} VALUE")).collect();
                    known.extend(switches.iter().map(|f| format!("--{f}")));
                    bail!("unknown flag --{name} (known: {})", known.join(", "));
                }
            } else {
                bail!("unexpected argument `{a}`");
            }
        }
        Ok(Self { values })
    }

    /// The value of `--name`, if given.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.values
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .and_then(|(_, v)| v.as_deref())
    }

    /// Every value of a repeatable `--name`, in order.
    pub fn values(&self, name: &str) -> Vec<&str> {
        self.values
            .iter()
            .filter(|(n, _)| n == name)
            .filter_map(|(_, v)| v.as_deref())
            .collect()
    }

    /// Whether `--name` was given.
    pub fn switch(&self, name: &str) -> bool {
        self.values.iter().any(|(n, _)| n == name)
    }

    /// The value of `--name` parsed, or `default`.
    pub fn parsed<T: std::str::FromStr>(&self, name: &str, default: T) -> anyhow::Result<T>
    where
        T::Err: std::fmt::Display,
    {
        match self.value(name) {
            None => Ok(default),
            Some(v) => v.parse().map_err(|e| anyhow::anyhow!("--{name} {v}: {e}")),
        }
    }
}

/// The track a `--track` value names, with an optional `--start X,Y,YAW`: a shipped name or a
/// path (racecar_gym folder, ROS map `.yaml`, centreline `.csv`; see `racing_track::TrackSource`).
pub fn load_track(spec: &str, start: Option<&str>) -> anyhow::Result<Arc<Track>> {
    let start = start.map(racing_sim::track::parse_pose).transpose()?;
    Ok(Arc::new(racing_sim::track::resolve_track(spec, start)?))
}

impl Flags {
    /// The track of `--track` (or `default`) and `--start`; see [`load_track`].
    pub fn track(&self, default: &str) -> anyhow::Result<Arc<Track>> {
        load_track(self.value("track").unwrap_or(default), self.value("start"))
    }
}
