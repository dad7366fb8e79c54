//! Resolved configs written before a key existed: what the simulator did then.
//!
//! A run's `config.toml` records every value of the simulator it ran in, so that `eval` and
//! `--resume` rebuild the same simulator. A key added later is absent from the older files, and
//! serde would give it today's default, which may be a different simulator. [`upgrade_resolved_env`]
//! fills each such key with the value that reproduces the older runs.

/// A value a legacy key is filled with.
#[derive(Clone, Copy, Debug)]
pub enum LegacyValue {
    /// A string (a preset or a choice).
    Str(&'static str),
    /// A number.
    Float(f64),
}

impl LegacyValue {
    fn to_toml(self) -> toml::Value {
        match self {
            LegacyValue::Str(s) => toml::Value::String(s.into()),
            LegacyValue::Float(x) => toml::Value::Float(x),
        }
    }
}

/// Keys of `[env]` added after the first resolved configs, with the value every older run had.
///
/// - `vehicle.preset`: the overlay reads the other `[env.vehicle]` fields onto this preset, so
///   the fields added with the racecar_gym car (drag, tyre grip, steering lag, …) take the first
///   car's values: `f1tenth_gym`.
/// - `vehicle.tyre_lag`: the first identification of the racecar_gym car had no tyre lag, and
///   its records name every other field: 0.
/// - `walls`: the walls were the raster contour of the drivable area: `raster`.
pub const LEGACY_ENV_KEYS: [(&str, LegacyValue); 3] = [
    ("vehicle.preset", LegacyValue::Str("f1tenth_gym")),
    ("vehicle.tyre_lag", LegacyValue::Float(0.0)),
    ("walls", LegacyValue::Str("raster")),
];

/// Fills the keys of [`LEGACY_ENV_KEYS`] that a resolved `[env]` table lacks. A table written
/// before `[env]` itself existed gets one.
pub fn upgrade_resolved_env(root: &mut toml::Table) {
    let env = root
        .entry("env")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(env) = env.as_table_mut() else {
        return; // not a table: deserialisation reports it, naming the key
    };
    for (key, value) in LEGACY_ENV_KEYS {
        let mut table = &mut *env;
        let mut parts = key.split('.').peekable();
        while let Some(part) = parts.next() {
            if parts.peek().is_none() {
                table.entry(part).or_insert_with(|| value.to_toml());
                break;
            }
            let next = table
                .entry(part)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            match next.as_table_mut() {
                Some(t) => table = t,
                None => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::VehiclePreset;
    use crate::EnvParams;

    #[test]
    fn a_config_without_the_new_keys_reads_as_the_first_simulator() {
        let mut root: toml::Table = toml::from_str("[env]\naction_repeat = 3\n").unwrap();
        upgrade_resolved_env(&mut root);
        let env: EnvParams = root["env"].clone().try_into().unwrap();
        assert_eq!(env.vehicle, VehiclePreset::F1tenthGym.params());
    }

    #[test]
    fn keys_that_are_present_are_kept() {
        let text =
            "[env]\nwalls = \"mesh\"\n[env.vehicle]\npreset = \"racecar_gym\"\ntyre_lag = 0.03\n";
        let mut root: toml::Table = toml::from_str(text).unwrap();
        let before = root.clone();
        upgrade_resolved_env(&mut root);
        assert_eq!(root, before);
    }

    #[test]
    fn a_racecar_gym_record_from_before_the_tyre_lag_has_none() {
        let text =
            "[env]\nwalls = \"mesh\"\n[env.vehicle]\npreset = \"racecar_gym\"\ncs_front = 47.27\n";
        let mut root: toml::Table = toml::from_str(text).unwrap();
        upgrade_resolved_env(&mut root);
        let env: EnvParams = root["env"].clone().try_into().unwrap();
        assert_eq!(env.vehicle.tyre_lag, 0.0);
        assert_eq!(env.vehicle.cs_front, 47.27);
        assert_eq!(env.vehicle.preset, VehiclePreset::RacecarGym);
    }
}
