use super::*;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("run-ckpt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
struct State {
    steps: u64,
}

fn write(dir: &Path, step: u64, keep: usize) -> PathBuf {
    commit::<RunError>(dir, step, keep, "x = 1\n", &State { steps: step }, |tmp| {
        std::fs::write(tmp.join(WEIGHTS), format!("weights {step}")).map_err(RunError::io(tmp))
    })
    .unwrap()
}

#[test]
fn commits_are_listed_by_step_and_only_the_newest_are_kept() {
    let dir = temp("keep");
    for step in [5, 100, 20] {
        write(&dir, step, 2);
    }
    let steps: Vec<u64> = list(&dir).unwrap().into_iter().map(|(s, _)| s).collect();
    assert_eq!(steps, [20, 100], "the oldest by step went, not by name");
    let newest = folder(&dir, 100);
    assert_eq!(newest.file_name().unwrap(), "step-0000000100");
    assert_eq!(load_state::<State>(&newest).unwrap(), State { steps: 100 });
    assert_eq!(
        std::fs::read_to_string(newest.join(CONFIG)).unwrap(),
        "x = 1\n"
    );
    assert!(!dir.join(".step-0000000100.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_leaves_the_previous_checkpoint_and_no_step_folder() {
    let dir = temp("fail");
    write(&dir, 10, 3);
    let e = commit::<RunError>(&dir, 20, 3, "", &State { steps: 20 }, |_| {
        Err(RunError::Checkpoint("disk full".into()))
    });
    assert!(e.is_err());
    let steps: Vec<u64> = list(&dir).unwrap().into_iter().map(|(s, _)| s).collect();
    assert_eq!(steps, [10]);
    assert!(!folder(&dir, 20).exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn older_layouts_are_listed_and_resolved() {
    let run = temp("legacy");
    let ckpts = run.join(CHECKPOINTS);
    // A model-free run of before the shared layout: `step-N`, `run.json`.
    let old = ckpts.join("step-2048");
    std::fs::create_dir_all(&old).unwrap();
    for f in [LEGACY_STATE, CONFIG, WEIGHTS] {
        std::fs::write(old.join(f), "{\"steps\": 2048}").unwrap();
    }
    write(&ckpts, 512, 3);
    let found = list(&ckpts).unwrap();
    assert_eq!(
        found.iter().map(|(s, _)| *s).collect::<Vec<_>>(),
        [512, 2048]
    );
    assert_eq!(state_path(&old), old.join(LEGACY_STATE));
    assert_eq!(resolve(&run).unwrap(), old);
    assert_eq!(resolve(&ckpts).unwrap(), old);
    assert_eq!(resolve(&old).unwrap(), old);
    // A run with no checkpoint resolves to its exported policy.
    let bare = temp("policy");
    let policy = bare.join(POLICY);
    std::fs::create_dir_all(&policy).unwrap();
    assert!(resolve(&bare)
        .unwrap_err()
        .to_string()
        .contains("no checkpoint at"));
    std::fs::write(policy.join(CONFIG), "").unwrap();
    std::fs::write(policy.join(WEIGHTS), "").unwrap();
    assert_eq!(resolve(&bare).unwrap(), policy);
    std::fs::remove_dir_all(&run).unwrap();
    std::fs::remove_dir_all(&bare).unwrap();
}

#[test]
fn resume_falls_back_past_checkpoints_that_do_not_load_and_sets_them_aside() {
    let dir = temp("resume");
    for step in [10, 20, 30] {
        write(&dir, step, 5);
    }
    assert!(!never_written(&dir).unwrap());
    // The two newest do not load.
    let load = |p: &Path| -> Result<u64, RunError> {
        let s: State = load_state(p)?;
        if s.steps > 10 {
            Err(RunError::Checkpoint(format!("{}: corrupt", p.display())))
        } else {
            Ok(s.steps)
        }
    };
    let (got, path, rejected) = newest_good(&dir, load).unwrap();
    assert_eq!((got, rejected.len()), (10, 2));
    assert_eq!(path, folder(&dir, 10));
    assert_eq!(rejected[0].path, folder(&dir, 30), "newest first");
    assert!(folder(&dir, 30).exists(), "newest_good moves nothing");
    let (got, _) = resume_point(&dir, load).unwrap();
    assert_eq!(got, 10);
    assert!(!folder(&dir, 30).exists());
    assert!(dir.join("rejected-step-0000000030").exists());
    assert_eq!(list(&dir).unwrap().len(), 1);
    // None loads: the error names each.
    let e = newest_good(&dir, |p: &Path| -> Result<(), RunError> {
        Err(RunError::Checkpoint(format!("{}: bad", p.display())))
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("no checkpoint in") && e.contains("step-0000000010: bad"),
        "{e}"
    );
    // Only set-aside ones left: the run was written, and must not start over.
    std::fs::remove_dir_all(folder(&dir, 10)).unwrap();
    assert!(!never_written(&dir).unwrap());
    let empty = temp("empty");
    assert!(never_written(&empty).unwrap());
    assert!(never_written(&empty.join("missing")).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&empty).unwrap();
}
