//! Config files: presets are overlays on the defaults, overrides and unknown keys, derived keys
//! refused, errors naming the file, resolved configs (the committed run records' included) read
//! back, and the committed policies load with their resolved configs.

use std::path::{Path, PathBuf};

use dreamer_agent::config::{DERIVED_KEYS, PRESETS};
use dreamer_agent::{ComputeChoice, DreamerConfig, ObsKind};

#[test]
fn presets_parse_and_paper_is_the_default() {
    for (name, _) in PRESETS {
        DreamerConfig::load(name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    assert_eq!(
        DreamerConfig::load("paper", &[]).unwrap(),
        DreamerConfig::default()
    );
}

#[test]
fn overrides_set_nested_keys_and_bare_words() {
    let c = DreamerConfig::load(
        "cpu",
        &[
            "model.obs=polarbarchart".into(),
            "rssm.cell=ls3c".into(),
            "train.batch = 7".into(),
        ],
    )
    .unwrap();
    assert_eq!(c.model.obs, ObsKind::Polarbarchart);
    assert_eq!(c.rssm.cell, ls3c::CellKind::Ls3c);
    assert_eq!(c.train.batch, 7);
}

#[test]
fn unknown_keys_are_named() {
    let e = DreamerConfig::from_toml("[train]\nbatchsize = 3\n", "x.toml", &[]).unwrap_err();
    assert!(e.to_string().contains("batchsize"), "{e}");
    let e = DreamerConfig::load("cpu", &["model.colour=1".into()]).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
    let e = DreamerConfig::from_toml("[nonsense]\n", "x.toml", &[]).unwrap_err();
    assert!(e.to_string().contains("nonsense"), "{e}");
}

#[test]
fn bad_values_and_sources_fail_clearly() {
    let e = DreamerConfig::load("cpu", &["model.obs=camera".into()]).unwrap_err();
    assert!(e.to_string().contains("camera"), "{e}");
    let e = DreamerConfig::load("cpu", &["train.gamma=1.5".into()]).unwrap_err();
    assert!(e.to_string().contains("train.gamma"), "{e}");
    let e = DreamerConfig::load("cpu", &["train.length=1".into()]).unwrap_err();
    assert!(e.to_string().contains("train.length"), "{e}");
    let e = DreamerConfig::load("nosuchpreset", &[]).unwrap_err();
    assert!(e.to_string().contains("nosuchpreset"), "{e}");
    let e = DreamerConfig::load("cpu", &["novalue".into()]).unwrap_err();
    assert!(e.to_string().contains("key=value"), "{e}");
    let e = DreamerConfig::load("cpu", &["train.compute=fp8".into()]).unwrap_err();
    assert!(e.to_string().contains("fp8"), "{e}");
    let c = DreamerConfig::load("cpu", &["train.compute=f32".into()]).unwrap();
    assert_eq!(c.train.compute, ComputeChoice::F32);
}

#[test]
fn resolved_config_round_trips() {
    let c = DreamerConfig::load("cpu", &["rssm.divergence=dcd".into()]).unwrap();
    let back = DreamerConfig::from_toml(&c.to_toml(), "resolved", &[]).unwrap();
    assert_eq!(back, c);
}

/// Every key of a preset differs from the default: a preset is an overlay, not a copy.
#[test]
fn presets_list_only_what_differs_from_the_defaults() {
    let defaults: toml::Table = DreamerConfig::default().to_toml().parse().unwrap();
    fn walk(preset: &toml::Table, defaults: &toml::Table, prefix: &str, same: &mut Vec<String>) {
        for (k, v) in preset {
            let key = format!("{prefix}{k}");
            match (v, defaults.get(k)) {
                (toml::Value::Table(p), Some(toml::Value::Table(d))) => {
                    walk(p, d, &format!("{key}."), same)
                }
                (v, Some(d)) if v == d => same.push(key),
                (_, Some(_)) => {}
                // An optional key, unset by default (`rssm.free_nats`, `rssm.kl_balance`): the
                // presets load (`presets_parse_and_paper_is_the_default`), so it is a key.
                (_, None) => {}
            }
        }
    }
    for (name, text) in PRESETS {
        let mut preset: toml::Table = text.parse().unwrap();
        // A stacked preset lists only what differs from its bases, resolved in order.
        // (As tables: a stack of bases need not be a valid config by itself, e.g. cpu's DCD on
        // DreamerV3's categorical latents.)
        let beneath = match preset.remove("base") {
            Some(toml::Value::Array(bases)) => {
                let bases: Vec<String> = bases
                    .iter()
                    .map(|b| b.as_str().unwrap().to_string())
                    .collect();
                let mut t = defaults.clone();
                run::preset::merge(
                    &mut t,
                    run::preset::resolve(&PRESETS, &bases, &[]).unwrap().table,
                );
                t
            }
            _ => defaults.clone(),
        };
        let mut same = Vec::new();
        walk(&preset, &beneath, "", &mut same);
        assert!(
            same.is_empty(),
            "preset {name} repeats what lies beneath it: {same:?}"
        );
    }
    // DreamerV3-cpu is DreamerV3 + cpu and at most the lines that differ (issue: no retyping).
    let v3_cpu: toml::Table = PRESETS
        .iter()
        .find(|(n, _)| *n == "dreamerv3-cpu")
        .unwrap()
        .1
        .parse()
        .unwrap();
    assert_eq!(v3_cpu["base"].as_array().unwrap().len(), 2);
    // The stack alone is refused, naming why (cpu's DCD on V3's categorical latents); the
    // preset's own lines make it a DreamerV3.
    let e = DreamerConfig::load_stack(&["dreamerv3".into(), "cpu".into()], &[]).unwrap_err();
    assert!(
        e.to_string().contains("preset `dreamerv3` + preset `cpu`"),
        "{e}"
    );
    let preset = DreamerConfig::load("dreamerv3-cpu", &[]).unwrap();
    assert_eq!(preset.rssm.deter, 200);
    assert!(
        PRESETS[0].1.parse::<toml::Table>().unwrap().is_empty(),
        "paper sets nothing"
    );
}

/// Regression: `rssm.embed` and `rssm.action` in a file or an override were silently replaced
/// by the derived values when the model was built.
#[test]
fn setting_a_derived_key_is_an_error_naming_it() {
    for key in DERIVED_KEYS {
        let (section, name) = key.split_once('.').unwrap();
        let file = format!("[{section}]\n{name} = 64\n");
        let e = DreamerConfig::from_toml(&file, "mine.toml", &[]).unwrap_err();
        assert!(
            e.to_string().contains(key) && e.to_string().contains("mine.toml"),
            "{e}"
        );
        let e = DreamerConfig::load("cpu", &[format!("{key}=64")]).unwrap_err();
        assert!(
            e.to_string().contains(key) && e.to_string().contains("override"),
            "{e}"
        );
    }
}

#[test]
fn non_finite_values_are_refused_naming_the_key() {
    for (set, key) in [
        ("env.reward.collision=nan", "env.reward.collision"),
        ("rssm.min_std=inf", "rssm.min_std"),
        ("model.motor_range=[0.0, nan]", "model.motor_range"),
    ] {
        let e = DreamerConfig::load("debug", &[set.into()]).unwrap_err();
        assert!(e.to_string().contains(key), "{set}: {e}");
    }
}

/// Regression: a malformed config file's error must name the file.
#[test]
fn a_malformed_config_file_is_named() {
    let dir = std::env::temp_dir().join(format!("dreamer-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("config.toml");
    std::fs::write(&path, "[train]\nsteps\n").unwrap();
    let e = DreamerConfig::load(path.to_str().unwrap(), &[]).unwrap_err();
    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
    let e = DreamerConfig::load(dir.join("none.toml").to_str().unwrap(), &[]).unwrap_err();
    assert!(e.to_string().contains("none.toml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn committed_configs(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            committed_configs(&path, out);
        } else if path.file_name().is_some_and(|n| n == "config.toml") {
            out.push(path);
        }
    }
}

fn results_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/results")
}

/// The committed Dreamer run records were resolved when `rssm.embed` and `rssm.action` were still
/// written: they read back as resolved configs, and their resolved form no longer has them.
#[test]
fn committed_resolved_configs_still_load() {
    let mut paths = Vec::new();
    committed_configs(&results_dir().join("dreamer"), &mut paths);
    assert!(paths.len() >= 10, "{paths:?}");
    for path in paths {
        let text = std::fs::read_to_string(&path).unwrap();
        let origin = path.display().to_string();
        let config =
            DreamerConfig::from_resolved_toml(&text, &origin).unwrap_or_else(|e| panic!("{e}"));
        let resolved = config.to_toml();
        assert!(!resolved.contains("embed ="), "{origin}");
        assert_eq!(
            DreamerConfig::from_toml(&resolved, &origin, &[]).unwrap(),
            config
        );
    }
}

/// `dreamer eval` of a committed record: every committed policy's config builds its agent and
/// its weights load into it.
#[test]
fn committed_policies_load() {
    let track = std::sync::Arc::new(racing_sim::Track::load("columbia").unwrap());
    let dir = results_dir().join("dreamer");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let run = entry.unwrap().path();
        if !run.join("policy").is_dir() {
            continue;
        }
        dreamer_agent::checkpoint::load_for_acting(&run, track.clone())
            .unwrap_or_else(|e| panic!("{}: {e}", run.display()));
        n += 1;
    }
    assert!(n >= 3, "{n} committed policies");
}
