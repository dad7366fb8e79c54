//! Tests of the search with a synthetic runner (a deterministic objective, no training), and of
//! the process runner with a fake `model-free` binary that keeps the CLI contract.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::bail;
use eval::{CurvePoint, RunDir};

use super::process::{check_meta, train_args, trial_dir, ProcessRunner};
use super::report::{dry_run, report};
use super::search::{median, read_trials, rung_value, search, Status, TrialRecord, TrialRunner};
use super::space::Dist::{Choice, Int, LogUniform, Uniform};
use super::space::Value::{Float as F, Int as I};
use super::space::{sample, space, Params, Value, SPACES};
use super::{parse, run, Plan, Schedule};

/// A fresh directory per test: tests run in parallel threads of one process.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-tune-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A PPO search of `trials` trials of 3000 agent steps in 3 rungs, evaluations every 500.
fn plan(out: &Path, trials: usize, startup: usize) -> Plan {
    Plan {
        algo: "ppo",
        space: space("ppo").unwrap().1,
        track: "columbia".to_string(),
        start: None,
        seed: 7,
        trials,
        startup,
        schedule: Schedule::new(3000, 3, 2).unwrap(),
        threads: None,
        out: out.to_path_buf(),
    }
}

/// A deterministic objective: trial `i` improves linearly to `quality[i]` at 3000 agent steps,
/// evaluated every 500. It records every call, and can fail or be interrupted (panic) at one
/// `(trial, budget)`.
#[derive(Default)]
struct Synthetic {
    quality: Vec<f32>,
    fail_at: Option<(usize, u64)>,
    panic_at: Option<(usize, u64)>,
    calls: Vec<(usize, u64, bool)>,
    params: BTreeMap<usize, Params>,
}

impl Synthetic {
    fn new(quality: &[f32]) -> Self {
        Self {
            quality: quality.to_vec(),
            ..Self::default()
        }
    }
}

impl TrialRunner for Synthetic {
    fn run_rung(
        &mut self,
        trial: usize,
        params: &Params,
        budget: u64,
        resume: bool,
    ) -> anyhow::Result<Vec<CurvePoint>> {
        self.calls.push((trial, budget, resume));
        self.params.insert(trial, params.clone());
        if self.panic_at == Some((trial, budget)) {
            panic!("the search is interrupted");
        }
        if self.fail_at == Some((trial, budget)) {
            bail!("model-free train exited with exit status: 1; stderr:\nboom in trial {trial}");
        }
        let q = self.quality[trial];
        Ok((1..=budget / 500)
            .map(|k| CurvePoint {
                step: k * 500,
                progress: q * (k * 500) as f32 / 3000.0,
            })
            .collect())
    }
}

fn statuses(records: &[TrialRecord]) -> Vec<Status> {
    records.iter().map(|r| r.status).collect()
}

#[test]
fn every_model_free_method_has_a_valid_space_under_its_own_section() {
    let mut algos: Vec<&str> = SPACES.iter().map(|(a, _)| *a).collect();
    algos.sort_unstable();
    assert_eq!(algos, crate::records::MODEL_FREE);
    for (algo, params) in SPACES {
        let mut keys: Vec<&str> = params.iter().map(|p| p.key).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), params.len(), "{algo}: a key twice");
        for p in params {
            assert!(p.key.starts_with(&format!("{algo}.")), "{}", p.key);
            match p.dist {
                LogUniform(lo, hi) => assert!(0.0 < lo && lo < hi, "{}", p.key),
                Uniform(lo, hi) => assert!(lo < hi, "{}", p.key),
                Int(lo, hi) => assert!(lo < hi, "{}", p.key),
                Choice(values) => assert!(values.len() >= 2, "{}", p.key),
            }
        }
    }
    assert!(space("a2c")
        .unwrap_err()
        .to_string()
        .contains("ppo, sac, d4pg, mpo"));
}

#[test]
fn samples_depend_on_seed_and_trial_only_and_keep_to_their_distributions() {
    let (_, ppo) = space("ppo").unwrap();
    assert_eq!(sample(ppo, 7, 3), sample(ppo, 7, 3));
    assert_ne!(sample(ppo, 7, 3), sample(ppo, 7, 4));
    assert_ne!(sample(ppo, 7, 3), sample(ppo, 8, 3));
    let draws: Vec<Params> = (0..300).map(|i| sample(ppo, 0, i)).collect();
    for p in ppo {
        let values: Vec<Value> = draws.iter().map(|d| d[p.key]).collect();
        for v in &values {
            match (p.dist, *v) {
                (LogUniform(lo, hi) | Uniform(lo, hi), F(x)) => {
                    assert!((lo..=hi).contains(&x), "{} = {x}", p.key)
                }
                (Int(lo, hi), I(i)) => assert!((lo..=hi).contains(&i), "{} = {i}", p.key),
                (Choice(choices), v) => assert!(choices.contains(&v), "{} = {v}", p.key),
                (d, v) => panic!("{}: {v:?} is not a draw of {d:?}", p.key),
            }
        }
        // Every choice and both ends of an integer range come up in 300 draws.
        match p.dist {
            Choice(choices) => assert!(choices.iter().all(|c| values.contains(c)), "{}", p.key),
            Int(lo, hi) => assert!(values.contains(&I(lo)) && values.contains(&I(hi))),
            _ => {}
        }
    }
    // Log-uniform: each decade of 1e-5..3e-3 gets its share (a uniform draw would put about 0.3 %
    // of the samples below 1e-4).
    let lr: Vec<f64> = draws
        .iter()
        .map(|d| match d["ppo.lr"] {
            F(x) => x,
            I(_) => unreachable!(),
        })
        .collect();
    let below = lr.iter().filter(|&&x| x < 1e-4).count();
    assert!((80..160).contains(&below), "{below} of 300 below 1e-4");
}

#[test]
fn a_rung_value_is_the_best_evaluation_so_far_and_needs_a_new_evaluation() {
    let curve: Vec<CurvePoint> = [(500, 0.2), (1000, 0.9), (1500, f32::NAN), (2000, 0.3)]
        .map(|(step, progress)| CurvePoint { step, progress })
        .to_vec();
    assert_eq!(rung_value(&curve[..2], 0).unwrap(), (0.9, 1000));
    // After the peak, the value keeps it; a non-finite evaluation does not count.
    assert_eq!(rung_value(&curve, 1000).unwrap(), (0.9, 2000));
    let e = rung_value(&curve, 2000).unwrap_err().to_string();
    assert!(e.contains("did not evaluate after agent step 2000"), "{e}");
    // A run that overshoots its budget (whole iterations) evaluates a little past it.
    let overshoot = [CurvePoint {
        step: 1024,
        progress: 0.5,
    }];
    assert_eq!(rung_value(&overshoot, 0).unwrap(), (0.5, 1024));
    assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
    assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
}

#[test]
fn trials_below_the_median_of_a_rung_are_pruned_after_the_startup_trials() {
    let dir = temp_dir("prune");
    let quality = [1.0, 2.0, 3.0, 0.5, 2.5, 0.1];
    let mut runner = Synthetic::new(&quality);
    let records = search(&plan(&dir, 6, 3), &mut runner).unwrap();
    use Status::{Complete as C, Pruned as P};
    // Trial 3 (0.5) and 5 (0.1) are below the median of rung 1 (2/3 of the 3000 steps' worth);
    // the first three cannot be pruned (fewer than 3 reports), 4 (2.5) is above every median.
    assert_eq!(statuses(&records), [C, C, C, P, C, P]);
    assert_eq!(records[3].rungs, [0.5 / 3.0]);
    assert_eq!(records[3].steps, 1000);
    assert_eq!(records[4].rungs.len(), 3);
    assert_eq!(records[4].best, Some(2.5));
    // Rungs run with growing budgets, the first fresh and the others resumed; a pruned trial
    // stops.
    let t4: Vec<_> = runner.calls.iter().filter(|c| c.0 == 4).collect();
    assert_eq!(t4, [&(4, 1000, false), &(4, 2000, true), &(4, 3000, true)]);
    assert_eq!(runner.calls.iter().filter(|c| c.0 == 5).count(), 1);
    // One line per state change: a start and one per rung.
    let lines = std::fs::read_to_string(dir.join("trials.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6 + (3 + 3 + 3 + 1 + 3 + 1));
    assert_eq!(
        read_trials(&dir.join("trials.jsonl")).unwrap()[&3],
        records[3]
    );

    // With more startup trials than there are, nothing is pruned.
    let dir = temp_dir("prune-startup");
    let records = search(&plan(&dir, 6, 10), &mut Synthetic::new(&quality)).unwrap();
    assert!(records.iter().all(|r| r.status == C));
}

#[test]
fn a_failed_trial_is_recorded_does_not_count_in_medians_and_the_search_goes_on() {
    let dir = temp_dir("fail");
    let mut runner = Synthetic::new(&[1.0, 2.0, 3.0, 0.5]);
    runner.fail_at = Some((1, 2000));
    let records = search(&plan(&dir, 4, 3), &mut runner).unwrap();
    use Status::{Complete as C, Failed};
    // Trial 1 reported rung 1 before failing; counted, it would make 3 reports and prune trial 3.
    assert_eq!(statuses(&records), [C, Failed, C, C]);
    assert_eq!(records[1].rungs.len(), 1);
    assert!(records[1]
        .error
        .as_deref()
        .unwrap()
        .contains("boom in trial 1"));
    // A rerun skips it like the finished ones.
    let mut again = Synthetic::new(&[]);
    assert_eq!(search(&plan(&dir, 4, 3), &mut again).unwrap(), records);
    assert!(again.calls.is_empty());
    let (table, _) = report(&plan(&dir, 4, 3), &records);
    assert!(table.contains("failed") && table.contains("model-free train exited"));
}

#[test]
fn a_rerun_continues_the_interrupted_trial_without_resampling() {
    let dir = temp_dir("resume");
    let quality = [1.0, 2.0, 3.0, 0.5, 2.5];
    let mut first = Synthetic::new(&quality);
    first.panic_at = Some((1, 2000));
    let interrupted = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        search(&plan(&dir, 5, 3), &mut first)
    }));
    assert!(interrupted.is_err());
    let on_disk = read_trials(&dir.join("trials.jsonl")).unwrap();
    assert_eq!(on_disk[&1].status, Status::Running);
    assert_eq!(on_disk[&1].rungs.len(), 1);

    let mut second = Synthetic::new(&quality);
    let records = search(&plan(&dir, 5, 3), &mut second).unwrap();
    // Trial 0 is not run again; trial 1 goes on from its second rung, resumed.
    assert_eq!(second.calls[0], (1, 2000, true));
    assert!(second.calls.iter().all(|c| c.0 != 0));
    assert_eq!(second.params[&1], first.params[&1]);
    assert_eq!(records[1].status, Status::Complete);
    assert_eq!(records[1].rungs.len(), 3);
    // A finished search grows with --trials: only the new trials run, with their own samples.
    let mut third = Synthetic::new(&[1.0, 2.0, 3.0, 0.5, 2.5, 2.0, 2.2]);
    let more = search(&plan(&dir, 7, 3), &mut third).unwrap();
    assert_eq!(more[..5], records[..]);
    let trials: Vec<usize> = third.calls.iter().map(|c| c.0).collect();
    assert!(trials.iter().all(|&t| t == 5 || t == 6), "{trials:?}");
    assert_eq!(third.params[&6], sample(plan(&dir, 7, 3).space, 7, 6));

    // Another seed would resample the interrupted trials: refused.
    let dir = temp_dir("resume-other-seed");
    let mut runner = Synthetic::new(&quality);
    runner.panic_at = Some((0, 1000));
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        search(&plan(&dir, 2, 3), &mut runner)
    }));
    let other = Plan {
        seed: 8,
        ..plan(&dir, 2, 3)
    };
    let e = search(&other, &mut Synthetic::new(&quality)).unwrap_err();
    assert!(e.to_string().contains("other parameters"), "{e}");
}

#[test]
fn a_directory_keeps_the_settings_of_its_search() {
    let dir = temp_dir("meta");
    let p = plan(&dir, 3, 3);
    check_meta(&p, false).unwrap();
    assert!(
        !dir.join("search.json").exists(),
        "a dry run writes nothing"
    );
    check_meta(&p, true).unwrap();
    check_meta(&plan(&dir, 10, 5), true).unwrap();
    let other_steps = Plan {
        schedule: Schedule::new(6000, 3, 2).unwrap(),
        ..plan(&dir, 3, 3)
    };
    let e = check_meta(&other_steps, true).unwrap_err().to_string();
    assert!(e.contains("other settings"), "{e}");
}

#[test]
fn bad_input_is_refused_with_a_reason() {
    let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    let err = |s: &str| match parse(&args(s)) {
        Ok(_) => panic!("`{s}` was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(err("a2c --track columbia --trials 3").contains("unknown algorithm `a2c`"));
    assert!(err("--track columbia --trials 3").contains("<ppo|sac|d4pg|mpo>"));
    assert!(err("ppo --track columbia").contains("--trials <N>"));
    assert!(err("ppo --track columbia --trials 0").contains("--trials must be at least 1"));
    assert!(err("ppo --trials 3").contains("--track"));
    assert!(err("ppo --track columbia --trials 3 --rungs 0").contains("--rungs must be"));
    assert!(err("ppo --track columbia --trials 3 --startup 0").contains("--startup"));
    assert!(err("ppo --track columbia --trials 3 --budget 5")
        .contains("unexpected argument '--budget'"));
    assert!(err("ppo --track columbia --trials three").contains("'three' for '--trials <N>'"));
    let o = parse(&args("sac --track columbia --trials 3 --dry-run")).unwrap();
    assert_eq!((o.algo, o.rungs, o.startup, o.seed), ("sac", 4, 3, 0));
    assert!(o.dry_run && o.steps.is_none());
    let e = Schedule::new(100_001, 4, 2).unwrap_err().to_string();
    assert!(e.contains("not a positive multiple of --rungs 4"), "{e}");
    let e = Schedule::new(3000, 3, 3).unwrap_err().to_string();
    assert!(e.contains("not divisible by --evals-per-rung 3"), "{e}");
    let s = Schedule::new(200_000, 4, 2).unwrap();
    assert_eq!(
        (s.rung_steps(), s.eval_every, s.budget(3)),
        (50_000, 25_000, 200_000)
    );
    // run() refuses them before loading a track or building anything.
    let flags = crate::cli::parse_flags(
        "tune",
        &args("ppo --track columbia --trials 2 --steps 1001 --dry-run"),
    )
    .unwrap();
    let e = run(flags).unwrap_err();
    assert!(e.to_string().contains("--steps 1001"), "{e}");
}

#[test]
fn the_train_command_sets_the_rung_checkpoints_and_the_parameters() {
    let dir = temp_dir("args");
    let mut p = plan(&dir, 1, 3);
    p.start = Some("0,0,1.57".to_string());
    p.threads = Some(2);
    let params = sample(p.space, 7, 0);
    let out = trial_dir(&dir, 0).display().to_string();
    let fresh = train_args(&p, 0, &params, 1000, false).join(" ");
    assert!(
        fresh.starts_with(&format!(
            "train --config ppo --track columbia --start 0,0,1.57 --seed 7 --out {out} --steps \
             1000 --set run.steps=3000 --set run.checkpoint_every=1000 --set run.eval_every=500 \
             --set ppo.clip="
        )),
        "{fresh}"
    );
    assert!(fresh.ends_with("--quiet --threads 2"), "{fresh}");
    assert_eq!(fresh.matches("--set ppo.").count(), p.space.len());
    // A resumed rung keeps the run's config: `model-free` refuses --set with --resume.
    let resumed = train_args(&p, 0, &params, 2000, true).join(" ");
    assert_eq!(
        resumed,
        format!(
            "train --config ppo --track columbia --start 0,0,1.57 --seed 7 --out {out} --steps \
             2000 --resume --quiet --threads 2"
        )
    );
    let plain = train_args(&plan(&dir, 1, 3), 0, &params, 1000, false);
    assert!(!plain.contains(&"--threads".to_string()) && !plain.contains(&"--start".to_string()));
    // The dry run lists the commands of every rung and writes nothing.
    let text = dry_run(&p, Path::new("model-free")).unwrap();
    assert_eq!(text.matches("model-free train").count(), 3);
    assert_eq!(text.matches("--resume").count(), 2);
    assert!(!dir.join("trials.jsonl").exists());
}

#[test]
fn the_best_complete_trial_becomes_a_toml_snippet() {
    let dir = temp_dir("best");
    let p = plan(&dir, 3, 3);
    let rec = |trial, status, best| TrialRecord {
        trial,
        status,
        params: sample(p.space, 7, trial),
        rungs: vec![best],
        best: Some(best),
        steps: 1000,
        error: None,
    };
    // A pruned trial with a higher early value is not the best: it did not train to the end.
    let records = [
        rec(0, Status::Complete, 0.8),
        rec(1, Status::Pruned, 1.5),
        rec(2, Status::Complete, 1.2),
    ];
    let (table, best) = report(&p, &records);
    let rows: Vec<&str> = table.lines().skip(4).collect();
    assert!(rows[0].trim_start().starts_with('1') && rows[1].trim_start().starts_with('2'));
    let best = best.unwrap();
    assert!(
        best.contains("trial 2, best evaluation progress 1.2000"),
        "{best}"
    );
    let toml: toml::Table = best.parse().unwrap();
    let ppo = toml["ppo"].as_table().unwrap();
    assert_eq!(ppo.len(), p.space.len());
    for (key, value) in &records[2].params {
        let got = &ppo[key.strip_prefix("ppo.").unwrap()];
        match value {
            I(i) => assert_eq!(got.as_integer(), Some(*i)),
            F(x) => assert_eq!(got.as_float(), Some(*x)),
        }
    }
    let (_, none) = report(&p, &records[1..2]);
    assert!(none.is_none());
}

/// A fake `model-free`: keeps the CLI contract (an existing run directory without `--resume` is
/// an error, `--resume` needs one and refuses `--set`, `--steps` is the total budget), evaluates
/// every `run.eval_every` agent steps of its config, and fails for seed 13 with a message on
/// stderr.
const FAKE_MODEL_FREE: &str = r#"#!/bin/sh
[ "$1" = train ] || { echo "usage: model-free train ..." >&2; exit 2; }
shift
out= resume=0 seed= steps= every= sets=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --set) sets=1; case "$2" in run.eval_every=*) every=${2#run.eval_every=} ;; esac; shift 2 ;;
    --resume) resume=1; shift ;;
    *) shift ;;
  esac
done
echo "fake model-free: out=$out steps=$steps resume=$resume"
if [ "$seed" = 13 ]; then echo "diverged at step 42" >&2; exit 1; fi
if [ -e "$out" ] && [ "$resume" = 0 ]; then echo "$out exists; use --resume" >&2; exit 3; fi
if [ "$resume" = 1 ] && [ ! -d "$out" ]; then echo "nothing to resume" >&2; exit 4; fi
if [ "$resume" = 1 ] && [ "$sets" = 1 ]; then echo "--set cannot change a run being resumed" >&2; exit 5; fi
mkdir -p "$out/checkpoints"
[ -f "$out/config.toml" ] || printf 'algo = "ppo"\n[run]\neval_every = %s\n' "$every" > "$out/config.toml"
every=$(sed -n 's/^eval_every = //p' "$out/config.toml")
echo "resume=$resume steps=$steps" >> "$out/calls"
step=$(cat "$out/step" 2>/dev/null || echo 0)
while [ "$step" -lt "$steps" ]; do
  step=$((step + every))
  echo "{\"step\":$step,\"progress\":$((step / 500)),\"episodes\":[]}" >> "$out/eval.jsonl"
done
echo "$step" > "$out/step"
echo finished > "$out/done"
"#;

#[test]
fn trials_run_as_model_free_processes_in_rungs() {
    let dir = temp_dir("process");
    let bin = dir.join("model-free");
    std::fs::write(&bin, FAKE_MODEL_FREE).unwrap();
    Command::new("chmod").arg("+x").arg(&bin).status().unwrap();
    let p = plan(&dir.join("search"), 2, 3);
    let mut runner = ProcessRunner {
        plan: &p,
        bin: Some(bin.clone()),
    };
    let records = search(&p, &mut runner).unwrap();
    assert_eq!(statuses(&records), [Status::Complete, Status::Complete]);
    assert_eq!(records[0].rungs, [2.0, 4.0, 6.0]);
    let run = trial_dir(&p.out, 1);
    let calls = std::fs::read_to_string(run.join("calls")).unwrap();
    assert_eq!(
        calls,
        "resume=0 steps=1000\nresume=1 steps=2000\nresume=1 steps=3000\n"
    );
    assert_eq!(RunDir::open(&run).unwrap().eval_curve().unwrap().len(), 6);
    let out = std::fs::read_to_string(p.out.join("logs/trial-001.out")).unwrap();
    assert_eq!(out.matches("fake model-free").count(), 3);

    // A failing run is a failed trial with the tail of its stderr.
    let p = Plan {
        seed: 13,
        ..plan(&dir.join("failing"), 2, 3)
    };
    let mut runner = ProcessRunner {
        plan: &p,
        bin: Some(bin),
    };
    let records = search(&p, &mut runner).unwrap();
    assert_eq!(statuses(&records), [Status::Failed, Status::Failed]);
    let e = records[0].error.as_deref().unwrap();
    assert!(
        e.contains("exit status: 1") && e.contains("diverged at step 42"),
        "{e}"
    );
}
