//! Follow-the-gap, the driver that proves the simulator: on each of the paper's tracks, from the
//! grid start, it completes at least one lap within the 40 s evaluation episode without touching
//! a wall.

use std::sync::Arc;

use baselines::classical::FollowTheGap;
use racing_sim::{run_episode, EnvParams, EpisodeMode, RacingEnv, Track};

#[test]
fn follow_the_gap_laps_every_track_without_collision() {
    for name in ["austria", "columbia", "treitlstrasse"] {
        let track = Arc::new(Track::load(name).unwrap());
        let mut env = RacingEnv::new(track, EnvParams::default(), EpisodeMode::Eval).unwrap();
        for seed in 0..2 {
            let summary = run_episode(
                &mut env,
                &mut FollowTheGap::default(),
                Some(seed),
                |_, _| {},
            )
            .unwrap();
            assert!(!summary.collision, "{name} seed {seed}: {summary:?}");
            assert!(summary.laps >= 1, "{name} seed {seed}: {summary:?}");
            assert!(summary.time >= 40.0 - 1e-3, "{name}: ran the whole episode");
            assert!(summary.lap_times[0] < 40.0 && summary.lap_times[0] > 10.0);
        }
    }
}
