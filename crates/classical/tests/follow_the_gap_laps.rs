//! Follow-the-gap, the driver that proves the simulator: on each of the paper's tracks, from the
//! grid start, it completes at least one lap within the 40 s evaluation episode without touching
//! a wall, in the first simulator (the f1tenth_gym car, raster walls).
//!
//! In the calibrated simulator it does not, as in racecar_gym, where the paper's "follow-the-gap
//! struggles" comes from: `docs/fidelity.md` compares the two.

use std::sync::Arc;

use classical::FollowTheGap;
use racing_sim::track::WallSource;
use racing_sim::vehicle::VehiclePreset;
use racing_sim::{run_episode, EnvParams, EpisodeMode, RacingEnv, Track};

#[test]
fn follow_the_gap_laps_every_track_without_collision() {
    for name in ["austria", "columbia", "treitlstrasse"] {
        let track = Arc::new(Track::load(name).unwrap());
        let first = EnvParams {
            vehicle: VehiclePreset::F1tenthGym.params(),
            walls: WallSource::Raster,
            ..EnvParams::default()
        };
        let mut env = RacingEnv::new(track, first, EpisodeMode::Eval).unwrap();
        for seed in 0..2 {
            let summary = run_episode(
                &mut env,
                &mut FollowTheGap::default().with_vehicle(&VehiclePreset::F1tenthGym.params()),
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
