//! The environment contract: determinism, action handling, collisions, laps, auto-reset.

mod common;

use std::sync::Arc;

use racing_sim::{
    run_episode, EnvParams, EpisodeMode, Obs, Policy, Pose, RacingEnv, SimError, Track, VecEnv,
    VecOutcome, VecStep,
};

use common::{ring_track, CentrelineFollower};

fn trajectory(env: &mut RacingEnv, seed: u64, steps: usize) -> Vec<(Pose, Vec<f32>, f32)> {
    env.reset(Some(seed));
    let mut out = Vec::new();
    for k in 0..steps {
        let action = [0.6, (k as f32 * 0.05).sin() * 0.3];
        let step = env.step(action).unwrap();
        out.push((step.info.pose, step.obs.scan.clone(), step.reward));
        if step.done() {
            env.reset(None);
        }
    }
    out
}

#[test]
fn same_seed_gives_identical_trajectories() {
    let track = ring_track(8.0, 3.0);
    let mut a = RacingEnv::new(track.clone(), EnvParams::default(), EpisodeMode::Train).unwrap();
    let mut b = RacingEnv::new(track.clone(), EnvParams::default(), EpisodeMode::Train).unwrap();
    let ta = trajectory(&mut a, 7, 300);
    let tb = trajectory(&mut b, 7, 300);
    assert_eq!(ta, tb);
    // A different seed starts elsewhere (random start) and draws other LiDAR noise.
    let tc = trajectory(&mut b, 8, 300);
    assert_ne!(ta[0].0, tc[0].0);
}

#[test]
fn vec_env_is_reproducible_across_thread_counts() {
    let track = ring_track(8.0, 3.0);
    let run = |threads| {
        let mut venv = VecEnv::new(
            track.clone(),
            EnvParams::default(),
            EpisodeMode::Train,
            3,
            threads,
        )
        .unwrap();
        let mut obs = venv.reset(11);
        let mut poses = Vec::new();
        for k in 0..200 {
            let actions: Vec<_> = (0..3)
                .map(|i| [1.0, ((k + i) as f32 * 0.1).sin()])
                .collect();
            let steps = venv.step(&actions).unwrap();
            poses.extend(steps.iter().map(|s| s.step.info.pose));
            obs = steps.iter().map(|s| s.next_obs().clone()).collect();
        }
        (poses, obs)
    };
    assert_eq!(run(1), run(2));
    assert_eq!(run(1), run(3));
}

/// Acts with `[1, sin(0.1·k + offset)]`, `k` counting its calls.
struct Weave {
    k: usize,
    offset: f32,
}

impl Policy for Weave {
    fn name(&self) -> &str {
        "weave"
    }
    fn act(&mut self, _: &Obs) -> [f32; 2] {
        self.k += 1;
        [1.0, ((self.k - 1) as f32 * 0.1 + self.offset).sin()]
    }
}

/// `n` training environments on `track`, stepped by `threads` threads.
fn training_envs(track: &Arc<Track>, n: usize, threads: usize) -> VecEnv {
    VecEnv::new(
        track.clone(),
        EnvParams::default(),
        EpisodeMode::Train,
        n,
        threads,
    )
    .unwrap()
}

/// `n` weaving drivers, the `i`-th offset by `i · spacing`.
fn weavers(n: usize, spacing: f32) -> Vec<Weave> {
    (0..n)
        .map(|i| Weave {
            k: 0,
            offset: spacing * i as f32,
        })
        .collect()
}

// Policies acting on their environments' threads give what the same actions chosen on the
// caller give, on any thread count; a policy or observation count that does not match is an
// error.
#[test]
fn step_with_policies_matches_step_with_their_actions() {
    let track = ring_track(8.0, 3.0);
    let make = |threads| training_envs(&track, 5, threads);
    let policies = || weavers(5, 1.0);
    let mut reference = make(1);
    let mut obs = reference.reset(3);
    let mut drivers = policies();
    let mut want = Vec::new();
    for _ in 0..150 {
        let actions: Vec<_> = drivers
            .iter_mut()
            .zip(&obs)
            .map(|(d, o)| d.act(o))
            .collect();
        let steps = reference.step(&actions).unwrap();
        want.extend(steps.iter().map(|s| s.step.info.pose));
        obs = steps.iter().map(|s| s.next_obs().clone()).collect();
    }
    for threads in [1, 2, 4] {
        let mut venv = make(threads);
        let mut obs = venv.reset(3);
        let mut drivers = policies();
        let mut got = Vec::new();
        for _ in 0..150 {
            let steps = venv.step_with(&mut drivers, &obs).unwrap();
            got.extend(steps.iter().map(|s| s.step.info.pose));
            obs = steps.iter().map(|s| s.next_obs().clone()).collect();
        }
        assert_eq!(got, want, "{threads} threads");
        assert!(matches!(
            venv.step_with(&mut drivers[..2], &obs),
            Err(SimError::ActionCount {
                expected: 5,
                got: 2
            })
        ));
        assert!(matches!(
            venv.step_with(&mut drivers, &obs[..4]),
            Err(SimError::ActionCount {
                expected: 5,
                got: 4
            })
        ));
    }
}

/// Whether an in-place step reported what the allocating step returned.
fn same_step(step: &VecStep, obs: &Obs, out: &VecOutcome) -> bool {
    let (s, o) = (&step.step, &out.outcome);
    s.reward == o.reward
        && s.terminated == o.terminated
        && s.truncated == o.truncated
        && s.info == o.info
        && step.next_obs() == obs
        && out.final_obs.as_ref() == step.reset_obs.as_ref().map(|_| &s.obs)
}

// Stepping into the caller's buffers gives the numbers the allocating steps give, ended
// episodes included (their final observation in `final_obs`, the reset one in the buffer), on
// any thread count.
#[test]
fn stepping_in_place_matches_stepping_with_new_observations() {
    let track = ring_track(8.0, 3.0);
    let make = |threads| training_envs(&track, 3, threads);
    let weave = || weavers(3, 2.0);
    for threads in [1, 2] {
        let (mut a, mut b) = (make(threads), make(threads));
        let (mut pa, mut pb) = (weave(), weave());
        let mut obs_a = a.reset(5);
        let mut obs_b = b.reset(5);
        let mut out = vec![VecOutcome::default(); 3];
        let mut ended = 0;
        for k in 0..300 {
            let steps = if k % 2 == 0 {
                b.step_with_into(&mut pb, &mut obs_b, &mut out).unwrap();
                a.step_with(&mut pa, &obs_a).unwrap()
            } else {
                // The same actions chosen on the caller, through `step` and `step_into`.
                let actions: Vec<_> = pa.iter_mut().zip(&obs_a).map(|(p, o)| p.act(o)).collect();
                for p in &mut pb {
                    p.k += 1;
                }
                b.step_into(&actions, &mut obs_b, &mut out).unwrap();
                a.step(&actions).unwrap()
            };
            for (i, step) in steps.iter().enumerate() {
                assert!(same_step(step, &obs_b[i], &out[i]), "step {k}, env {i}");
                ended += usize::from(step.step.done());
            }
            obs_a = steps.into_iter().map(VecStep::into_next_obs).collect();
        }
        assert!(
            ended >= 2,
            "{ended} episodes ended: the reset path is not exercised"
        );
        // A non-finite action is that environment's error; the others have stepped.
        let before = obs_b.clone();
        let e = b.step_into(
            &[[0.5, 0.0], [f32::NAN, 0.0], [0.5, 0.0]],
            &mut obs_b,
            &mut out,
        );
        assert!(
            matches!(e, Err(SimError::NonFiniteAction { index: 0, .. })),
            "{e:?}"
        );
        assert_eq!(obs_b[1], before[1]);
        assert_ne!(obs_b[0], before[0]);
        assert_ne!(obs_b[2], before[2]);
        assert!(matches!(
            b.step_with_into(&mut pb, &mut obs_b, &mut out[..2]),
            Err(SimError::ActionCount {
                expected: 3,
                got: 2
            })
        ));
    }
}

#[test]
fn vec_env_resets_finished_episodes_automatically() {
    let track = ring_track(8.0, 3.0);
    let mut venv = VecEnv::new(track, EnvParams::default(), EpisodeMode::Train, 2, 1).unwrap();
    venv.reset(0);
    // Full throttle, full lock: the car hits the outer wall quickly.
    let mut resets = 0;
    for _ in 0..400 {
        let steps = venv.step(&[[1.0, -1.0], [1.0, -1.0]]).unwrap();
        for s in &steps {
            if s.step.done() {
                assert!(s.reset_obs.is_some());
                resets += 1;
            } else {
                assert!(s.reset_obs.is_none());
            }
        }
    }
    assert!(resets >= 2, "{resets}");
    assert!(matches!(
        venv.step(&[[0.0, 0.0]]),
        Err(SimError::ActionCount {
            expected: 2,
            got: 1
        })
    ));
}

#[test]
fn non_finite_actions_are_errors_and_out_of_range_ones_are_clamped() {
    let track = ring_track(8.0, 3.0);
    let mut env = RacingEnv::new(track, EnvParams::default(), EpisodeMode::Eval).unwrap();
    assert!(matches!(env.step([0.0, 0.0]), Err(SimError::NeedsReset)));
    env.reset(Some(0));
    let err = env.step([f32::NAN, 0.0]).unwrap_err();
    assert!(matches!(err, SimError::NonFiniteAction { index: 0, .. }));
    assert!(err.to_string().contains("not finite"));
    assert!(matches!(
        env.step([0.0, f32::INFINITY]),
        Err(SimError::NonFiniteAction { index: 1, .. })
    ));
    let step = env.step([3.0, -2.0]).unwrap();
    assert_eq!(step.info.clamped_actions, 2);
    let step = env.step([0.5, 0.0]).unwrap();
    assert_eq!(step.info.clamped_actions, 2);
}

#[test]
fn driving_into_a_wall_terminates_with_the_collision_penalty() {
    let track = ring_track(8.0, 3.0);
    let mut env = RacingEnv::new(track, EnvParams::default(), EpisodeMode::Eval).unwrap();
    env.reset(Some(0));
    let mut last = None;
    for _ in 0..300 {
        // Hard right from a counter-clockwise circle's start: straight into the outer wall.
        let step = env.step([1.0, -1.0]).unwrap();
        let done = step.done();
        last = Some(step);
        if done {
            break;
        }
    }
    let step = last.unwrap();
    assert!(step.terminated && !step.truncated);
    assert!(step.info.collision);
    assert!(step.reward < 0.0, "{}", step.reward);
}

#[test]
fn laps_are_counted_and_timed_on_a_circle() {
    let track = ring_track(6.0, 3.0);
    let mut env = RacingEnv::new(track.clone(), EnvParams::default(), EpisodeMode::Eval).unwrap();
    let mut driver = CentrelineFollower {
        track: track.clone(),
        speed: 2.5,
        reverse: false,
    };
    let mut max_jump = 0.0f32;
    let mut last = None::<f32>;
    let summary = run_episode(&mut env, &mut driver, Some(0), |_, s| {
        if let Some(l) = last {
            max_jump = max_jump.max((s.info.lap_progress - l).abs());
        }
        last = Some(s.info.lap_progress);
    })
    .unwrap();
    let length = track.centreline.length;
    assert!(!summary.collision);
    // 40 s at ~2.5 m/s on a ~37.7 m lap: about 2.5 laps.
    let expected = 40.0 * summary.mean_speed / length;
    assert!(
        (summary.best_lap_progress - expected).abs() < 0.25,
        "{} vs {expected}",
        summary.best_lap_progress
    );
    assert_eq!(summary.laps as f32, summary.best_lap_progress.floor());
    assert_eq!(summary.lap_times.len(), summary.laps as usize);
    for t in &summary.lap_times[1..] {
        let expected_time = length / summary.mean_speed;
        assert!(
            (t - expected_time).abs() / expected_time < 0.2,
            "{t} vs {expected_time}"
        );
    }
    // Progress is continuous across the finish line: no step jumps by a lap.
    assert!(max_jump < 0.01, "{max_jump}");
    assert!(summary.total_reward > 100.0 * (summary.best_lap_progress - 0.05));
}

#[test]
fn driving_backwards_loses_progress_and_is_flagged_wrong_way() {
    let track = ring_track(6.0, 3.0);
    let mut params = EnvParams::default();
    params.reward.terminate_on_wrong_way = true;
    let mut env = RacingEnv::new(track.clone(), params, EpisodeMode::Eval).unwrap();
    let start = track.grid_starts[0];
    env.reset(Some(0));
    env.reset_to(Pose::new(
        start.x,
        start.y,
        start.yaw + std::f32::consts::PI,
    ));
    let mut driver = CentrelineFollower {
        track: track.clone(),
        speed: 2.0,
        reverse: true,
    };
    let mut obs = env.reset_to(Pose::new(
        start.x,
        start.y,
        start.yaw + std::f32::consts::PI,
    ));
    let mut saw_wrong_way = false;
    let mut last = None;
    for _ in 0..400 {
        let step = env.step(driver.act(&obs)).unwrap();
        saw_wrong_way |= step.info.wrong_way;
        let done = step.done();
        obs = step.obs.clone();
        last = Some(step);
        if done {
            break;
        }
    }
    let step = last.unwrap();
    assert!(saw_wrong_way);
    assert!(
        step.terminated && !step.info.collision,
        "ended by the wrong-way rule"
    );
    assert!(step.info.lap_progress < 0.0, "{}", step.info.lap_progress);
    assert_eq!(step.info.laps, 0);
}

#[test]
fn evaluation_episodes_are_truncated_at_forty_seconds() {
    let track = ring_track(6.0, 3.0);
    let params = EnvParams::default();
    let mut env = RacingEnv::new(track, params.clone(), EpisodeMode::Eval).unwrap();
    env.reset(Some(0));
    let mut steps = 0;
    loop {
        let step = env.step([-1.0, 0.0]).unwrap();
        steps += 1;
        if step.done() {
            assert!(step.truncated && !step.terminated);
            let t = step.info.time;
            assert!(
                t >= 40.0 - 1e-4 && t < 40.0 + params.control_period(),
                "{t}"
            );
            break;
        }
    }
    assert_eq!(steps, (40.0 / params.control_period()).ceil() as usize);
}

#[test]
fn invalid_parameters_are_named() {
    let track = ring_track(6.0, 3.0);
    let params = EnvParams {
        action_repeat: 0,
        ..EnvParams::default()
    };
    let err = RacingEnv::new(track, params, EpisodeMode::Eval)
        .err()
        .unwrap();
    assert!(err.to_string().contains("action_repeat"), "{err}");
}

#[test]
fn shipped_tracks_start_clear_of_the_walls() {
    for name in ["austria", "columbia", "treitlstrasse"] {
        let track = Arc::new(Track::load(name).unwrap());
        let mut env = RacingEnv::new(track, EnvParams::default(), EpisodeMode::Eval).unwrap();
        env.reset(Some(0));
        let step = env.step([0.0, 0.0]).unwrap();
        assert!(!step.info.collision, "{name}");
        assert!(step.obs.scan.iter().all(|r| (0.25..=15.0).contains(r)));
    }
}
