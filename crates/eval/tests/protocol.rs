//! The evaluation protocol on a synthetic circular track.

mod common;

use common::{ring_track, Follower};
use eval::{ActMode, EvalError, EvalProtocol, Policy, Stochastic};
use racing_sim::{EnvParams, EpisodeMode, Obs, RacingEnv};

#[test]
fn episodes_follow_the_protocol() {
    let track = ring_track(6.0, 3.0);
    let protocol = EvalProtocol {
        episodes: 3,
        time_limit: 10.0,
        seed: 7,
    };
    let params = EnvParams::default();
    let mut driver = Follower {
        track: track.clone(),
        speed: 2.5,
        resets: 0,
    };
    let result = protocol
        .evaluate(track.clone(), &params, &mut driver)
        .unwrap();
    assert_eq!(driver.resets, 3, "one reset per episode");
    assert_eq!(result.policy, "follower");
    let seeds: Vec<u64> = result.episodes.iter().map(|e| e.seed).collect();
    assert_eq!(seeds, [7, 8, 9]);
    let steps = (10.0 / params.control_period()).ceil() as u32;
    for e in &result.episodes {
        assert!(!e.collision);
        assert_eq!(e.steps, steps, "truncated at the protocol's time limit");
        assert!((e.time - 10.0).abs() < params.control_period());
        // About 10 s at ~2.5 m/s on a ~37.7 m lap.
        let expected = 10.0 * e.mean_speed / track.centreline.length;
        assert!(
            (e.progress - expected).abs() < 0.1,
            "{} vs {expected}",
            e.progress
        );
        assert_eq!(e.laps as f32, e.progress.floor());
    }
    let a = &result.aggregate;
    assert_eq!((a.episodes, a.collisions), (3, 0));
    assert!(a.progress.min <= a.progress.mean && a.progress.mean <= a.progress.max);
    assert!(a.progress.mean > 0.4, "{}", a.progress.mean);
    assert!(a.mean_speed > 1.5 && a.mean_speed < 3.0, "{}", a.mean_speed);
    // Same protocol, same episodes.
    let again = protocol.evaluate(track, &params, &mut driver).unwrap();
    assert_eq!(again, result);
}

/// Full throttle straight ahead: leaves the circle through its outer wall.
struct Crash;

impl Policy for Crash {
    fn name(&self) -> &str {
        "crash"
    }
    fn act(&mut self, _: &Obs) -> [f32; 2] {
        [1.0, 0.0]
    }
}

#[test]
fn collisions_are_counted() {
    let track = ring_track(6.0, 3.0);
    let protocol = EvalProtocol {
        episodes: 2,
        ..EvalProtocol::default()
    };
    let result = protocol
        .evaluate(track, &EnvParams::default(), &mut Crash)
        .unwrap();
    assert_eq!(result.aggregate.collisions, 2);
    assert!(result.episodes.iter().all(|e| e.collision && e.time < 40.0));
    assert_eq!(result.aggregate.best_lap_time, None);
}

#[test]
fn mismatched_environments_and_bad_parameters_are_rejected() {
    let track = ring_track(6.0, 3.0);
    let protocol = EvalProtocol {
        time_limit: 10.0,
        ..EvalProtocol::default()
    };
    let params = EnvParams::default();
    let mut forty = RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Eval).unwrap();
    let err = protocol.run(&mut forty, &mut Crash).unwrap_err();
    assert!(matches!(err, EvalError::Protocol(_)), "{err}");
    let mut train = RacingEnv::new(
        track.clone(),
        protocol.env_params(&params),
        EpisodeMode::Train,
    )
    .unwrap();
    assert!(matches!(
        protocol.run(&mut train, &mut Crash),
        Err(EvalError::Protocol(_))
    ));
    let none = EvalProtocol {
        episodes: 0,
        ..EvalProtocol::default()
    };
    assert!(matches!(
        none.evaluate(track, &params, &mut Crash),
        Err(EvalError::Protocol(_))
    ));
}

/// Brakes when sampling, drives when taking the mode: shows which mode the episodes ran in.
struct Moody {
    mode: ActMode,
}

impl Policy for Moody {
    fn name(&self) -> &str {
        "moody"
    }
    fn act(&mut self, _: &Obs) -> [f32; 2] {
        match self.mode {
            ActMode::Mode => [0.3, 0.0],
            ActMode::Sample => [-1.0, 0.0],
        }
    }
}

impl Stochastic for Moody {
    fn act_mode(&self) -> ActMode {
        self.mode
    }
    fn set_act_mode(&mut self, mode: ActMode) {
        self.mode = mode;
    }
}

#[test]
fn stochastic_policies_are_evaluated_in_mode_and_restored() {
    let track = ring_track(6.0, 3.0);
    let protocol = EvalProtocol {
        episodes: 1,
        time_limit: 2.0,
        seed: 0,
    };
    let mut env = protocol.env(track, &EnvParams::default()).unwrap();
    let mut agent = Moody {
        mode: ActMode::Sample,
    };
    let result = protocol.run_in_mode(&mut env, &mut agent).unwrap();
    assert!(result.episodes[0].progress > 0.0, "drove in mode");
    assert_eq!(agent.mode, ActMode::Sample, "mode restored");
}
