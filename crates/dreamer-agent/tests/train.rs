//! End-to-end checks of training on the real Austria track with the tiny `debug` preset: the
//! world-model loss falls, imagination gradients reach the actor (and only the right losses
//! reach each module), resume reproduces an uninterrupted run, bad runs fail clearly.

mod common;

use std::path::PathBuf;

use dreamer_agent::replay::{Episode, Replay};
use dreamer_agent::train::{MetricsRecord, Silent, TrainOptions, Trainer};
use dreamer_agent::{Agent, DreamerConfig};
use eval::RunDir;
use nn::Tape;
use racing_sim::{EpisodeMode, RacingEnv};
use rand::SeedableRng;

fn options(out: PathBuf, sets: &[&str]) -> TrainOptions {
    common::debug_options(out, sets)
}

#[test]
fn world_model_loss_falls_on_a_tiny_run() {
    let metrics = common::tiny_run_metrics("loss", &[]);
    let model = |r: &MetricsRecord| r.loss["loss/model"];
    let first = model(&metrics[0]);
    let last: f32 = metrics[metrics.len() - 3..].iter().map(model).sum::<f32>() / 3.0;
    assert!(last < 0.9 * first, "model loss {first} → {last}");
}

/// A replay of a few short random-ish episodes and an agent of the `debug` preset.
fn agent_and_replay(sets: &[&str]) -> (Agent, Replay) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let config = DreamerConfig::load("debug", &sets).unwrap();
    let agent = Agent::new(&config, common::austria(), 1).unwrap();
    let mut env =
        RacingEnv::new(common::austria(), config.env.clone(), EpisodeMode::Train).unwrap();
    let mut replay = Replay::new(config.env.lidar.n_rays, 10_000);
    for k in 0..2 {
        let mut obs = env.reset(Some(k));
        let mut ep = Episode::default();
        ep.push(&obs.scan, obs.pose, [0.0; 2], 0.0, false);
        for t in 0..40 {
            let a = [0.5, ((t as f32) * 0.3).sin() * 0.5];
            let s = env.step(a).unwrap();
            ep.push(&s.obs.scan, s.obs.pose, a, s.reward, s.terminated);
            obs = s.obs;
            if s.terminated {
                break;
            }
        }
        replay.add(ep);
    }
    (agent, replay)
}

#[test]
fn imagination_gradients_reach_the_actor_and_only_the_right_losses_reach_each_module() {
    for obs in ["lidar", "lidaroccupancy", "polarbarchart"] {
        let (agent, replay) = agent_and_replay(&[&format!("model.obs={obs}"), "rssm.cell=gru"]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let batch = agent.sample_batch(&replay, &mut rng).unwrap();
        let tape = Tape::new(&agent.store);
        let model = agent.world_model.loss(&tape, &batch, &mut rng).unwrap();
        let start = model.observed.flatten();
        let behavior = agent
            .behavior
            .loss(&agent.world_model, &start, &batch.live_rows(), &mut rng)
            .unwrap();
        let g_model = tape.backward_retain(model.loss).unwrap();
        let g_actor = tape.backward_retain(behavior.actor).unwrap();
        let g_value = tape.backward(behavior.value).unwrap();
        let store = &agent.store;
        let norm = |g: &nn::Grads, prefix: &str| -> Option<f64> {
            let ids = store.ids_with_prefix(prefix);
            let gs: Vec<_> = ids.iter().filter_map(|&id| g.param(id)).collect();
            (!gs.is_empty()).then(|| {
                gs.iter()
                    .map(|t| t.data().iter().map(|v| (*v as f64).powi(2)).sum::<f64>())
                    .sum::<f64>()
                    .sqrt()
            })
        };
        // The actor learns from the return through the imagined dynamics.
        let actor = norm(&g_actor, "actor/").expect("actor gradient");
        assert!(
            actor > 0.0 && actor.is_finite(),
            "{obs}: actor grad {actor}"
        );
        // That gradient passes through the RSSM and the reward head (pure dynamics backprop)...
        assert!(norm(&g_actor, "rssm/img1").unwrap() > 0.0, "{obs}");
        assert!(norm(&g_actor, "reward/").unwrap() > 0.0, "{obs}");
        // ...but imagination starts are stopped: nothing reaches the encoder or the posterior.
        assert!(
            norm(&g_actor, "rssm/obs1").is_none_or(|n| n == 0.0),
            "{obs}"
        );
        // The model loss does not touch actor or value; the value loss only the value.
        assert!(norm(&g_model, "actor/").is_none(), "{obs}");
        assert!(norm(&g_model, "value/").is_none(), "{obs}");
        assert!(norm(&g_model, "decoder/").unwrap() > 0.0, "{obs}");
        assert!(norm(&g_value, "value/").unwrap() > 0.0, "{obs}");
        assert!(norm(&g_value, "actor/").is_none(), "{obs}");
        assert!(norm(&g_value, "rssm/").is_none(), "{obs}");
    }
}

/// `(step, progress)` of each evaluation in `eval.jsonl` of the run in `dir`.
fn evals(dir: &std::path::Path) -> Vec<(u64, f32)> {
    common::evals(dir)
}

#[test]
fn resume_after_a_stop_gives_the_same_metrics_as_an_uninterrupted_run() {
    common::assert_resume_matches_uninterrupted("resume", &[]);
}

#[test]
fn behavior_warmup_updates_only_the_world_model() {
    let (mut agent, replay) = agent_and_replay(&[]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let snapshot = |agent: &Agent, prefix: &str| -> Vec<f32> {
        agent
            .store
            .ids_with_prefix(prefix)
            .iter()
            .flat_map(|&id| agent.store.get(id).data().to_vec())
            .collect()
    };
    let (actor, value, rssm) = (
        snapshot(&agent, "actor/"),
        snapshot(&agent, "value/"),
        snapshot(&agent, "rssm/"),
    );
    let batch = agent.sample_batch(&replay, &mut rng).unwrap();
    let losses = agent.train_step(&batch, false, &mut rng).unwrap();
    assert!(!losses.contains_key("loss/actor") && losses.contains_key("loss/model"));
    assert_eq!(snapshot(&agent, "actor/"), actor);
    assert_eq!(snapshot(&agent, "value/"), value);
    assert_ne!(snapshot(&agent, "rssm/"), rssm);
    let losses = agent.train_step(&batch, true, &mut rng).unwrap();
    assert!(losses.contains_key("diag/actor_mean_motor") && losses.contains_key("diag/reward_ev"));
    assert_ne!(snapshot(&agent, "actor/"), actor);
}

#[test]
fn an_exported_policy_evaluates_like_its_checkpoint() {
    use dreamer_agent::checkpoint;
    use eval::Stochastic;
    let out = common::scratch("dreamer-test", "export");
    Trainer::new(&options(out.clone(), &["train.steps=450"]))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap();
    let ckpt = checkpoint::resolve(&out).unwrap();
    // The whole checkpoint, as training left it.
    let load = |dir: &std::path::Path| {
        let config = checkpoint::config(dir).unwrap();
        let mut agent = Agent::new(&config, common::austria(), 0).unwrap();
        checkpoint::load_weights(dir, &mut agent, false).unwrap();
        agent.set_eval_action(dreamer_agent::EvalAction::Mean);
        agent.set_act_mode(eval::ActMode::Mode);
        agent
    };
    // A run directory holding only the exported policy (as shipped) resolves to it.
    let shipped = common::scratch("dreamer-test", "export-shipped");
    let bytes = checkpoint::export_policy(&load(&ckpt), &ckpt, &shipped.join("policy")).unwrap();
    assert!(bytes > 0);
    let policy = checkpoint::resolve(&shipped).unwrap();
    assert_eq!(policy, shipped.join("policy"));
    assert!(!policy.join("replay.bin").exists());
    // Only what acting needs: no decoder, reward or continuation head, critic or optimiser.
    let tensors = nn::checkpoint::load_tensors(&policy.join("weights.safetensors")).unwrap();
    assert!(
        tensors.keys().all(|k| checkpoint::is_acting(k)),
        "{:?}",
        tensors.keys()
    );
    assert!(tensors.keys().any(|k| k.starts_with("actor/")));
    let acting = |dir: &std::path::Path| {
        let (mut agent, _) = checkpoint::load_for_acting(dir, common::austria()).unwrap();
        agent.set_eval_action(dreamer_agent::EvalAction::Mean);
        agent
    };
    let config = checkpoint::config(&ckpt).unwrap();
    let protocol = dreamer_agent::train::eval_protocol(&config);
    let progress = |mut agent: Agent| {
        let mut env = protocol.env(common::austria(), &config.env).unwrap();
        protocol
            .run(&mut env, &mut agent)
            .unwrap()
            .aggregate
            .progress
            .mean
    };
    assert_eq!(progress(load(&ckpt)), progress(acting(&policy)));
    assert_eq!(progress(acting(&ckpt)), progress(acting(&policy)));
    for d in [out, shipped] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_runs_fail_with_messages_that_name_the_problem() {
    let out = common::scratch("dreamer-test", "bad");
    // Resuming a run that does not exist.
    let mut opts = options(out.clone(), &[]);
    opts.resume = true;
    let e = Trainer::new(&opts).err().expect("no run to resume");
    assert!(e.to_string().contains(&out.display().to_string()), "{e}");
    // Starting over an existing run.
    let mut t = Trainer::new(&options(out.clone(), &["train.steps=450"])).unwrap();
    t.run(None, &mut Silent).unwrap();
    let e = Trainer::new(&options(out.clone(), &[]))
        .err()
        .expect("run exists");
    assert!(e.to_string().contains("--resume"), "{e}");
    // A checkpoint folder without a checkpoint.
    let e = dreamer_agent::checkpoint::resolve(&out.join("nothing-here")).unwrap_err();
    assert!(e.to_string().contains("no checkpoint"), "{e}");
    // A corrupt weights file is named.
    let ckpt = dreamer_agent::checkpoint::resolve(&out).unwrap();
    std::fs::write(ckpt.join("weights.safetensors"), b"garbage").unwrap();
    let config = dreamer_agent::checkpoint::config(&ckpt).unwrap();
    let mut agent = Agent::new(&config, common::austria(), 0).unwrap();
    let e = dreamer_agent::checkpoint::load_weights(&ckpt, &mut agent, true).unwrap_err();
    assert!(e.to_string().contains("weights.safetensors"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_nan_in_training_stops_the_run_naming_it_and_resume_continues_from_the_last_good_checkpoint() {
    let out = common::scratch("dreamer-test", "nan-guard");
    let sets = ["train.steps=1400", "schedule.eval_every=400"];
    let stopped = Trainer::new(&options(out.clone(), &sets))
        .unwrap()
        .run(Some(900), &mut Silent)
        .unwrap();
    assert!(!stopped);
    let checkpoints = RunDir::open(&out).unwrap().checkpoints_dir();
    let before = dreamer_agent::checkpoint::list(&checkpoints).unwrap();
    assert!(!before.is_empty());
    let state = |c: &PathBuf| std::fs::read(c.join("state.json")).unwrap();
    let states: Vec<Vec<u8>> = before.iter().map(state).collect();

    // Inject: every reward of the replay becomes NaN, so the next update's reward loss is NaN.
    let mut resumed = options(out.clone(), &[]);
    resumed.resume = true;
    let mut trainer = Trainer::new(&resumed).unwrap();
    let mut poisoned = Replay::new(trainer.replay.n_rays(), u64::MAX);
    for ep in trainer.replay.episodes() {
        let mut ep: Episode = ep.clone();
        ep.rewards.fill(f32::NAN);
        poisoned.add(ep);
    }
    trainer.replay = poisoned;
    let err = trainer.run(None, &mut Silent).unwrap_err().to_string();
    eprintln!("{err}");
    for needle in [
        "training diverged",
        "at update",
        "agent step",
        "loss term `reward` of the world model is NaN",
        "last good checkpoint",
    ] {
        assert!(err.contains(needle), "{needle:?} not in: {err}");
    }
    // Nothing was saved after the divergence: the same checkpoints, byte for byte.
    let after = dreamer_agent::checkpoint::list(&checkpoints).unwrap();
    assert_eq!(after, before);
    assert_eq!(after.iter().map(state).collect::<Vec<_>>(), states);
    // The run goes on from the last good checkpoint.
    assert!(Trainer::new(&resumed)
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    let _ = std::fs::remove_dir_all(&out);
}

// `--steps 300` used to run to the end of the first prefill episode (667 agent steps on the
// `cpu` preset): the prefill finished whole episodes whatever the run's length.
#[test]
fn a_run_shorter_than_its_first_prefill_episode_stops_at_its_step_count() {
    let out = common::scratch("dreamer-test", "short-run");
    // The debug preset's prefill is 400 steps of follow-the-gap episodes of 333 steps (10 s).
    assert!(Trainer::new(&options(out.clone(), &["train.steps=100"]))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    let evals = RunDir::open(&out).unwrap().read_eval().unwrap().records;
    assert_eq!(evals.last().map(|r| r.step), Some(100));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resuming_a_finished_run_adds_no_duplicate_final_evaluation() {
    let out = common::scratch("dreamer-test", "finished-resume");
    let sets = ["train.steps=700", "schedule.eval_every=300"];
    assert!(Trainer::new(&options(out.clone(), &sets))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    let eval = || std::fs::read_to_string(out.join("eval.jsonl")).unwrap();
    let metrics = || std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    let (e0, m0) = (eval(), metrics());
    let mut resumed = options(out.clone(), &[]);
    resumed.resume = true;
    for _ in 0..2 {
        assert!(Trainer::new(&resumed)
            .unwrap()
            .run(None, &mut Silent)
            .unwrap());
        assert_eq!(eval(), e0);
        assert_eq!(metrics(), m0);
    }
    // Extending the finished run evaluates on the schedule again, and at its new end.
    resumed.steps = Some(1300);
    assert!(Trainer::new(&resumed)
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    let steps: Vec<u64> = RunDir::open(&out)
        .unwrap()
        .read_eval()
        .unwrap()
        .records
        .iter()
        .map(|r| r.step)
        .collect();
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "{steps:?}");
    assert!(*steps.last().unwrap() >= 1300, "{steps:?}");
    assert!(steps.len() >= e0.lines().count() + 2, "{steps:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resuming_a_run_stopped_before_its_first_checkpoint_starts_it_over() {
    let (a, b) = (
        common::scratch("dreamer-test", "early-a"),
        common::scratch("dreamer-test", "early-b"),
    );
    let sets = ["train.steps=900", "schedule.eval_every=300"];
    assert!(Trainer::new(&options(a.clone(), &sets))
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    // Stopped right after the prefill: a config and log lines, but no checkpoint yet (a kill
    // there left the run impossible to resume).
    assert!(!Trainer::new(&options(b.clone(), &sets))
        .unwrap()
        .run(Some(1), &mut Silent)
        .unwrap());
    let checkpoints = RunDir::open(&b).unwrap().checkpoints_dir();
    assert!(dreamer_agent::checkpoint::list(&checkpoints)
        .unwrap()
        .is_empty());
    assert!(!std::fs::read_to_string(b.join("metrics.jsonl"))
        .unwrap()
        .is_empty());
    let mut resumed = options(b.clone(), &[]);
    resumed.resume = true;
    assert!(Trainer::new(&resumed)
        .unwrap()
        .run(None, &mut Silent)
        .unwrap());
    let losses = |d: &std::path::Path| -> Vec<(u64, Vec<(String, f32)>)> {
        RunDir::open(d)
            .unwrap()
            .read_metrics::<MetricsRecord>()
            .unwrap()
            .records
            .into_iter()
            .map(|r| (r.step, r.loss.into_iter().collect()))
            .collect()
    };
    assert_eq!(evals(&a), evals(&b));
    assert_eq!(losses(&a), losses(&b));
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}
