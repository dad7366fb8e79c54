//! The batch against plain `RacingEnv`s driven by hand: autoreset modes, thread counts, errors.

use super::*;

/// Episodes of three steps (0.09 s at 30 ms), so that autoresets come quickly.
fn short_params() -> EnvParams {
    EnvParams {
        train_time_limit: 0.09,
        ..EnvParams::default()
    }
}

fn track() -> Arc<Track> {
    Arc::new(Track::load("austria").unwrap())
}

fn batch(track: &Arc<Track>, n: usize, threads: usize, autoreset: Autoreset) -> Batch {
    let params = short_params();
    let encoder = ObsEncoder::new(&["scan".to_string()], 64, &params).unwrap();
    Batch::new(
        track.clone(),
        params,
        EpisodeMode::Train,
        encoder,
        n,
        threads,
        autoreset,
    )
    .unwrap()
}

fn reference(track: &Arc<Track>, seed: u64) -> (RacingEnv, Obs) {
    let mut env = RacingEnv::new(track.clone(), short_params(), EpisodeMode::Train).unwrap();
    let obs = env.reset(Some(seed));
    (env, obs)
}

/// A scan buffer for `n` environments and the buffers view of it.
fn buffers(scan: &mut [f32]) -> ObsBuffers<'_> {
    ObsBuffers {
        scan,
        chart: &mut [],
        occupancy: &mut [],
    }
}

const ACTION: Action = [0.6, 0.1];

#[test]
fn next_step_resets_on_the_step_after_the_end_and_ignores_its_action() {
    let track = track();
    let mut b = batch(&track, 2, 1, Autoreset::NextStep);
    let mut scan = vec![0.0; 2 * 1080];
    b.reset(&[Some(7), Some(8)], None, None, buffers(&mut scan))
        .unwrap();
    let (mut env, obs) = reference(&track, 7);
    assert_eq!(&scan[..1080], &obs.scan[..]);
    for k in 1..=3 {
        let out = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap();
        let step = env.step(ACTION).unwrap();
        assert_eq!(&scan[..1080], &step.obs.scan[..], "step {k}");
        assert_eq!(out[0].truncated, k == 3);
        assert_eq!(out[0].reward, step.reward);
        assert!(!out[0].was_reset && out[0].final_obs.is_none());
    }
    // The episode ended: this step resets instead (even with a NaN action, which is ignored).
    let out = b
        .step(&[[f32::NAN, 0.0], ACTION], buffers(&mut scan))
        .unwrap();
    let first = env.reset(None);
    assert!(out[0].was_reset);
    assert_eq!(
        (out[0].reward, out[0].terminated, out[0].truncated),
        (0.0, false, false)
    );
    assert_eq!(out[0].info.steps, 0);
    assert_eq!(out[0].info.pose, first.pose);
    assert_eq!(&scan[..1080], &first.scan[..]);
    // And the new episode steps on as a fresh one.
    let out = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap();
    let step = env.step(ACTION).unwrap();
    assert_eq!(out[0].info.steps, 1);
    assert_eq!(&scan[..1080], &step.obs.scan[..]);
}

#[test]
fn same_step_returns_the_next_episode_and_the_final_observation_apart() {
    let track = track();
    let mut b = batch(&track, 1, 1, Autoreset::SameStep);
    let mut scan = vec![0.0; 1080];
    b.reset(&[Some(3)], None, None, buffers(&mut scan)).unwrap();
    let (mut env, _) = reference(&track, 3);
    for _ in 0..2 {
        let out = b.step(&[ACTION], buffers(&mut scan)).unwrap();
        env.step(ACTION).unwrap();
        assert!(out[0].final_obs.is_none());
    }
    let out = b.step(&[ACTION], buffers(&mut scan)).unwrap();
    let last = env.step(ACTION).unwrap();
    let first = env.reset(None);
    assert!(out[0].truncated && !out[0].was_reset);
    assert_eq!(out[0].reward, last.reward);
    let (final_obs, final_info) = out[0].final_obs.as_ref().expect("the final observation");
    assert_eq!(final_obs, &last.obs);
    assert_eq!(final_info.steps, 3);
    assert_eq!(&scan[..], &first.scan[..]);
    assert_eq!(out[0].info.steps, 0);
}

#[test]
fn disabled_refuses_to_step_ended_environments_and_changes_nothing() {
    let track = track();
    let mut b = batch(&track, 2, 1, Autoreset::Disabled);
    let mut scan = vec![0.0; 2 * 1080];
    let e = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap_err();
    assert!(matches!(e, PyEnvError::NeedsReset(_)), "{e}");
    b.reset(&[Some(1), Some(2)], None, None, buffers(&mut scan))
        .unwrap();
    for _ in 0..3 {
        b.step(&[ACTION; 2], buffers(&mut scan)).unwrap();
    }
    // Reset only the first: the second still needs one, and the error says which.
    let before = scan.clone();
    let infos = b
        .reset(
            &[None, None],
            Some(&[true, false]),
            None,
            buffers(&mut scan),
        )
        .unwrap();
    assert!(infos[0].is_some() && infos[1].is_none());
    assert_eq!(
        &scan[1080..],
        &before[1080..],
        "the row not reset is untouched"
    );
    let e = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap_err();
    assert!(
        e.to_string().contains("environments [1] need a reset"),
        "{e}"
    );
    // Nothing moved: the first environment's next step is its first.
    b.reset(
        &[None, None],
        Some(&[false, true]),
        None,
        buffers(&mut scan),
    )
    .unwrap();
    let out = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap();
    assert_eq!(out[0].info.steps, 1);
}

#[test]
fn a_non_finite_action_is_refused_before_any_environment_moves() {
    let track = track();
    let mut b = batch(&track, 3, 2, Autoreset::NextStep);
    let mut scan = vec![0.0; 3 * 1080];
    b.reset(&[Some(5), Some(6), Some(7)], None, None, buffers(&mut scan))
        .unwrap();
    let e = b
        .step(&[ACTION, ACTION, [0.0, f32::INFINITY]], buffers(&mut scan))
        .unwrap_err();
    assert!(e.to_string().contains("action of environment 2"), "{e}");
    let e = b.step(&[ACTION; 2], buffers(&mut scan)).unwrap_err();
    assert!(e.to_string().contains("expected 3 actions"), "{e}");
    let out = b.step(&[ACTION; 3], buffers(&mut scan)).unwrap();
    let (mut env, _) = reference(&track, 5);
    let step = env.step(ACTION).unwrap();
    assert!(out.iter().all(|o| o.info.steps == 1));
    assert_eq!(&scan[..1080], &step.obs.scan[..]);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let track = track();
    let run = |threads: usize| {
        let mut b = batch(&track, 5, threads, Autoreset::NextStep);
        assert_eq!(b.threads(), threads);
        let mut scan = vec![0.0; 5 * 1080];
        let seeds: Vec<Option<u64>> = (0..5).map(|i| Some(100 + i)).collect();
        b.reset(&seeds, None, None, buffers(&mut scan)).unwrap();
        let mut trace = Vec::new();
        for k in 0..8 {
            let actions: Vec<Action> = (0..5)
                .map(|i| [0.2 * i as f32 - 0.4, 0.1 * k as f32 - 0.3])
                .collect();
            let out = b.step(&actions, buffers(&mut scan)).unwrap();
            trace.push((
                scan.clone(),
                out.iter().map(|o| o.reward).collect::<Vec<_>>(),
            ));
        }
        trace
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_start_pose_places_the_car_and_wrong_sizes_are_refused() {
    let track = track();
    let mut b = batch(&track, 1, 1, Autoreset::Disabled);
    let mut scan = vec![0.0; 1080];
    let pole = track.grid_starts[1];
    let infos = b
        .reset(&[Some(1)], None, Some(pole), buffers(&mut scan))
        .unwrap();
    assert_eq!(infos[0].as_ref().unwrap().pose, pole);
    let e = b
        .reset(&[None, None], None, None, buffers(&mut scan))
        .unwrap_err();
    assert!(e.to_string().contains("expected 1 seeds"), "{e}");
    let mut short = vec![0.0; 100];
    let e = b
        .reset(&[None], None, None, buffers(&mut short))
        .unwrap_err();
    assert!(
        e.to_string().contains("output buffer holds 100 values"),
        "{e}"
    );
}
