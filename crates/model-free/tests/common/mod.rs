//! What the model-free tests share: the ring track, scratch run directories, a training run,
//! the PyTorch fixtures, and the comparison of a resumed run with an uninterrupted one.
#![allow(dead_code)] // each test binary uses a part

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use model_free::replay::Batch;
use model_free::train::Trainer;
use model_free::MfConfig;
use nn::{ParamStore, Tensor};
use racing_sim::Track;

/// The ring of centreline radius 5 m, 2.4 m wide; built once per test binary. Driving straight
/// from the start hits the outer wall within an eighth of a lap.
pub fn ring() -> Arc<Track> {
    static TRACK: std::sync::OnceLock<Arc<Track>> = std::sync::OnceLock::new();
    TRACK
        .get_or_init(|| Arc::new(Track::ring(3.8, 6.2, 0.05).expect("ring")))
        .clone()
}

/// An empty scratch directory named after the test and this process.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mf-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

/// The preset `name` for the ring tests: 36 pooled rays, one simulator thread, then `sets`.
pub fn ring_preset(name: &str, sets: &[&str]) -> MfConfig {
    let mut all = vec!["obs.rays=36".to_string(), "run.threads=1".to_string()];
    all.extend(sets.iter().map(|s| s.to_string()));
    MfConfig::load(name, &all).expect("config")
}

/// Trains `config` on the ring (seed 0) into `out` up to `budget` agent steps.
pub fn train(config: MfConfig, out: &Path, resume: bool, budget: u64) {
    let mut t =
        Trainer::new(config, ring(), ("ring", None), 0, out, resume, budget).expect("trainer");
    t.run(budget, |_| {}).expect("run");
}

/// The evaluation progress of a run, in order.
pub fn progress(dir: &Path) -> Vec<f32> {
    eval::RunDir::open(dir)
        .unwrap()
        .eval_curve()
        .unwrap()
        .iter()
        .map(|p| p.progress)
        .collect()
}

/// `metrics.jsonl` without its wall-clock times.
pub fn metrics(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect()
}

/// Trains `config` to `budget` in one go and, in another directory, to `budget / 2` and then
/// resumed to `budget` (its `run.checkpoint_every` must be `budget / 2`), and asserts the two
/// end with the same weights and optimiser moments, the same `files` in the last checkpoint,
/// and the same evaluations and metrics. Returns the metrics, for checks of their content.
pub fn assert_resume_is_exact(
    name: &str,
    config: impl Fn() -> MfConfig,
    budget: u64,
    files: &[&str],
) -> Vec<serde_json::Value> {
    let whole = scratch(&format!("{name}-whole"));
    train(config(), &whole, false, budget);
    let parts = scratch(&format!("{name}-parts"));
    train(config(), &parts, false, budget / 2);
    train(config(), &parts, true, budget);
    // The shared layout: `checkpoints/step-NNNNNNNNNN/`.
    let last = format!("checkpoints/step-{budget:010}");
    let tensors = |dir: &Path| {
        nn::checkpoint::load_tensors(&dir.join(&last).join("weights.safetensors"))
            .unwrap()
            .into_iter()
            .map(|(k, t)| (k, t.data().to_vec()))
            .collect::<Vec<_>>()
    };
    let (a, b) = (tensors(&whole), tensors(&parts));
    assert!(
        a.iter().any(|(k, _)| k.contains("opt/m/")),
        "Adam moments are saved"
    );
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "`{name}` differs after resuming");
    }
    let file = |dir: &Path, f: &str| std::fs::read(dir.join(&last).join(f)).unwrap();
    // Equal tensors, and equal files too (nn writes the header with its keys sorted).
    for f in ["weights.safetensors"].iter().chain(files) {
        assert!(
            file(&whole, f) == file(&parts, f),
            "{f} differs after resuming"
        );
    }
    assert_eq!(progress(&whole), progress(&parts));
    let m = metrics(&whole);
    assert_eq!(m, metrics(&parts));
    for d in [whole, parts] {
        std::fs::remove_dir_all(d).ok();
    }
    m
}

/// The PyTorch fixture `tests/fixtures/{name}.safetensors`.
pub fn fixture(name: &str) -> BTreeMap<String, Tensor> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{name}.safetensors"));
    nn::checkpoint::load_tensors(&path)
        .unwrap_or_else(|e| panic!("{e} (run tools/make_{name}_fixture.py)"))
}

/// `ours` equals `theirs` element by element within `rel` relative and `abs` absolute error.
#[track_caller]
pub fn close(what: &str, ours: &[f32], theirs: &[f32], rel: f32, abs: f32) {
    assert_eq!(ours.len(), theirs.len(), "{what}: lengths");
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert!(
            (a - b).abs() <= rel * b.abs() + abs,
            "{what}[{i}]: ours {a}, PyTorch {b}"
        );
    }
}

/// Exports the newest checkpoint of the run in `out` to `out/policy` and asserts the export holds
/// exactly the learner's acting weights (its `acting_groups`, no critic, target network or
/// optimiser state), each equal to the checkpoint's, and drives one evaluation episode exactly
/// as the checkpoint does. A policy exported with every weight (as policies were before) drives
/// the same, and converting it in place gives the same policy, its run state unchanged.
pub fn assert_export_drives_as_checkpoint(out: &Path) {
    use model_free::checkpoint::{export_policy, in_groups, resolve};
    let ckpt = resolve(out).unwrap();
    let policy = out.join("policy");
    let bytes = export_policy(&ckpt, &policy).unwrap();
    let full = std::fs::metadata(ckpt.join("weights.safetensors"))
        .unwrap()
        .len();
    assert!(
        bytes * 2 < full,
        "the export drops the critics and Adam's moments: {bytes} of {full} bytes"
    );
    let all = nn::checkpoint::load_tensors(&ckpt.join("weights.safetensors")).unwrap();
    let kept = nn::checkpoint::load_tensors(&policy.join("weights.safetensors")).unwrap();
    let loaded = model_free::train::Loaded::read(&ckpt).unwrap();
    let groups = loaded.algo.acting_groups();
    let store = loaded.algo.params();
    let acting: Vec<String> = store
        .ids()
        .into_iter()
        .map(|id| store.name(id).to_string())
        .filter(|n| in_groups(groups, n))
        .collect();
    assert!(
        !acting.is_empty() && acting.len() < store.len(),
        "{acting:?}"
    );
    let mut names: Vec<&String> = kept.keys().collect();
    names.sort();
    let mut expected: Vec<&String> = acting.iter().collect();
    expected.sort();
    assert_eq!(names, expected, "the policy holds the acting weights only");
    for (name, t) in &kept {
        assert_eq!(t.data(), all[name].data(), "`{name}` as in the checkpoint");
    }
    let drive = |dir: &Path| {
        let mut loaded = model_free::train::Loaded::read(dir).unwrap();
        let protocol = eval::EvalProtocol {
            episodes: 1,
            ..Default::default()
        };
        let mut env = protocol.env(ring(), &loaded.config.env).unwrap();
        let mut driver = loaded.driver().unwrap();
        protocol
            .run_in_mode(&mut env, &mut driver)
            .unwrap()
            .episodes
    };
    // The checkpoint read whole, as resuming reads it, acts as the policy does.
    let mut whole = model_free::train::Loaded::read(&ckpt).unwrap();
    whole.algo.load(&ckpt).unwrap();
    let episodes = {
        let protocol = eval::EvalProtocol {
            episodes: 1,
            ..Default::default()
        };
        let mut env = protocol.env(ring(), &whole.config.env).unwrap();
        let mut driver = whole.driver().unwrap();
        protocol
            .run_in_mode(&mut env, &mut driver)
            .unwrap()
            .episodes
    };
    assert_eq!(episodes, drive(&ckpt));
    assert_eq!(episodes, drive(&policy));
    // A policy as exported before: every weight but optimiser moments and target networks,
    // and the run state as `run.json`.
    let legacy = out.join("legacy-policy");
    std::fs::create_dir_all(&legacy).unwrap();
    std::fs::copy(ckpt.join("config.toml"), legacy.join("config.toml")).unwrap();
    std::fs::copy(ckpt.join("state.json"), legacy.join("run.json")).unwrap();
    let mut old = ParamStore::new();
    for (name, t) in &all {
        if !name.starts_with("target/") && !name.contains("opt/") {
            old.add(name.clone(), t.clone());
        }
    }
    nn::checkpoint::save(&legacy.join("weights.safetensors"), &old, &[]).unwrap();
    assert_eq!(episodes, drive(&legacy));
    let run_json = std::fs::read(legacy.join("run.json")).unwrap();
    export_policy(&legacy, &legacy).unwrap();
    let file = |dir: &Path, f: &str| std::fs::read(dir.join(f)).unwrap();
    assert!(file(&legacy, "weights.safetensors") == file(&policy, "weights.safetensors"));
    assert_eq!(
        file(&legacy, "run.json"),
        run_json,
        "the run state is kept as it is"
    );
    assert!(!legacy.join("state.json").exists());
    assert_eq!(episodes, drive(&legacy));
    // A policy without its actor is refused naming the file and the weight.
    let mut critics = ParamStore::new();
    critics.add("critic/0/weight", Tensor::zeros([2, 2]));
    nn::checkpoint::save(&legacy.join("weights.safetensors"), &critics, &[]).unwrap();
    let err = model_free::train::Loaded::read(&legacy)
        .err()
        .expect("refused");
    let msg = err.to_string();
    let names_one = acting.iter().any(|n| msg.contains(n.as_str()));
    assert!(msg.contains("legacy-policy") && names_one, "{msg}");
    std::fs::remove_dir_all(&legacy).unwrap();
}

/// Sets every parameter of `store` to the fixture's tensor of the same name.
pub fn set_weights(store: &mut ParamStore, f: &BTreeMap<String, Tensor>) {
    for id in store.ids() {
        let name = store.name(id).to_string();
        let w = f
            .get(&name)
            .unwrap_or_else(|| panic!("fixture lacks `{name}`"));
        assert_eq!(w.dims(), store.get(id).dims(), "{name}");
        store.set(id, w.clone());
    }
}

/// The fixture's replay batch (`obs`, `actions`, `rewards`, `discounts`, `next_obs`).
pub fn batch(f: &BTreeMap<String, Tensor>) -> Batch {
    Batch {
        obs: f["obs"].clone(),
        actions: f["actions"].clone(),
        rewards: f["rewards"].clone(),
        discounts: f["discounts"].clone(),
        next_obs: f["next_obs"].clone(),
    }
}

/// Asserts an evaluation curve whose first point is the untrained policy learned to drive
/// round the ring: its best is over a lap and half a lap above the start, and it ends above
/// the start.
#[track_caller]
pub fn assert_learned(curve: &[f32]) {
    let first = curve[0];
    let best = curve[1..].iter().copied().fold(0.0, f32::max);
    let last = curve[curve.len() - 1];
    assert!(
        best > 1.0 && best > first + 0.5 && last > first,
        "evaluation progress {curve:?}"
    );
}
