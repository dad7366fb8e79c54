//! Closed-loop checks of the classical controllers on a synthetic circular track: pure and vector
//! pursuit track a circle of known radius, the MPC keeps every bound at every step, an
//! infeasible MPC problem falls back and is counted, and the LiDAR drivers go round without
//! touching a wall.

use std::sync::Arc;

use baselines::classical::{
    DisparityExtender, Mpc, MpcParams, PurePursuit, PurePursuitParams, ReferencePath, SpeedProfile,
    SpeedProfileParams, VectorPursuit, VectorPursuitParams,
};
use racing_sim::vehicle::BodyVelocity;
use racing_sim::{EnvParams, EpisodeMode, Obs, Policy, Pose, RacingEnv, Track};

const RADIUS: f32 = 5.0;

/// A counter-clockwise circle of radius [`RADIUS`] about the origin, 1.2 m free on each side,
/// starting at (R, 0) heading +y. Built once per test binary: tests run in parallel threads of one
/// process, and each writing and deleting the same temp file made one fail to find it.
fn circle_track() -> Arc<Track> {
    static TRACK: std::sync::OnceLock<Arc<Track>> = std::sync::OnceLock::new();
    TRACK.get_or_init(build_circle_track).clone()
}

fn build_circle_track() -> Arc<Track> {
    let n = 320;
    let mut csv = String::from("# x_m,y_m,w_tr_right_m,w_tr_left_m\n");
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        csv += &format!("{},{},1.2,1.2\n", RADIUS * a.cos(), RADIUS * a.sin());
    }
    let path = std::env::temp_dir().join(format!("baselines-circle-{}.csv", std::process::id()));
    std::fs::write(&path, csv).expect("temp file");
    let track = Track::from_centreline_csv(&path, 0.05).expect("circle track");
    let _ = std::fs::remove_file(&path);
    Arc::new(track)
}

fn env(track: &Arc<Track>) -> RacingEnv {
    RacingEnv::new(track.clone(), EnvParams::default(), EpisodeMode::Eval).expect("env")
}

/// Drives `steps` control steps, calling `check` with the policy and observation before each
/// step; panics on a wall hit. Returns the radii of the rear axle over the last half.
fn drive<P: Policy>(
    track: &Arc<Track>,
    policy: &mut P,
    steps: usize,
    mut check: impl FnMut(&P, &Obs),
) -> Vec<f32> {
    let mut env = env(track);
    policy.reset();
    let mut obs = env.reset(Some(0));
    let mut radii = Vec::new();
    for i in 0..steps {
        let action = policy.act(&obs);
        check(policy, &obs);
        let step = env.step(action).expect("step");
        assert!(
            !step.info.collision,
            "wall hit at step {i}: {:?}",
            step.info.pose
        );
        obs = step.obs;
        if i >= steps / 2 {
            let rear = baselines::classical::rear_axle(obs.pose, 0.17145);
            radii.push(rear.length());
        }
    }
    radii
}

fn slow_profile() -> SpeedProfileParams {
    SpeedProfileParams {
        max_speed: 2.5,
        ..SpeedProfileParams::default()
    }
}

#[test]
fn pure_pursuit_tracks_a_circle_of_known_radius() {
    let track = circle_track();
    let params = PurePursuitParams {
        profile: slow_profile(),
        ..PurePursuitParams::default()
    };
    let mut pp = PurePursuit::new(params, track.clone());
    let radii = drive(&track, &mut pp, 400, |_, _| {});
    // Pure pursuit cuts inside a circle by roughly L_d²/(2R)·(something small); 10 cm covers it.
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.1, "radius error {worst}");
}

#[test]
fn vector_pursuit_tracks_a_circle_of_known_radius() {
    let track = circle_track();
    let pursuit = PurePursuitParams {
        profile: slow_profile(),
        ..PurePursuitParams::default()
    };
    let mut vp = VectorPursuit::new(
        VectorPursuitParams {
            pursuit,
            ..Default::default()
        },
        track.clone(),
    );
    let radii = drive(&track, &mut vp, 400, |_, _| {});
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.1, "radius error {worst}");
}

#[test]
fn mpc_respects_every_bound_in_every_step() {
    let track = circle_track();
    // No time limit: on a loaded test machine a 20 ms limit could turn a solve into a fallback.
    let params = MpcParams {
        time_limit: 10.0,
        ..MpcParams::default()
    };
    let mut mpc = Mpc::new(params, track.clone());
    let p = mpc.params().clone();
    let b = p.bounds.clone();
    let tol = 1e-6;
    let mut checked = 0;
    let radii = drive(&track, &mut mpc, 300, |mpc, obs| {
        let plan = mpc.plan().expect("a plan");
        assert_eq!(
            plan.age,
            0,
            "every step solved: {checked} {:?} {obs:?}",
            mpc.last_status()
        );
        let rate = b.max_steer_rate * p.dt + tol;
        for (k, u) in plan.inputs.iter().enumerate() {
            assert!(u[1].abs() <= b.max_steer + tol, "steer {k}: {u:?}");
            assert!(
                u[0] <= b.max_accel + tol && u[0] >= -b.max_brake - tol,
                "accel {k}: {u:?}"
            );
            let prev = if k == 0 {
                obs.steer as f64
            } else {
                plan.inputs[k - 1][1]
            };
            assert!(
                (u[1] - prev).abs() <= rate,
                "steer rate {k}: {} -> {}",
                prev,
                u[1]
            );
        }
        for (k, z) in plan.states.iter().enumerate().skip(1) {
            assert!(
                z[2] <= b.max_speed + tol && z[2] >= b.min_speed - tol,
                "speed {k}: {z:?}"
            );
        }
        checked += 1;
    });
    assert_eq!(checked, 300);
    assert_eq!(mpc.fallbacks(), 0);
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.3, "radius error {worst}");
    let stats = mpc.solve_time_stats().expect("timed");
    assert_eq!(stats.count, 300);
    assert!(stats.median_ms < 25.0, "{stats:?}");
}

#[test]
fn an_infeasible_qp_falls_back_to_braking_and_is_counted() {
    let track = circle_track();
    let mut mpc = Mpc::new(MpcParams::default(), track.clone());
    // 9 m/s is far above the 5 m/s speed bound: no admissible deceleration reaches it within one
    // step, so the QP is primal infeasible.
    let start = track.grid_starts[0];
    let obs = Obs {
        scan: vec![10.0; 1080],
        pose: Pose::new(start.x, start.y, start.yaw),
        velocity: BodyVelocity {
            vx: 9.0,
            vy: 0.0,
            yaw_rate: 0.0,
        },
        steer: 0.3,
    };
    let [motor, steering] = mpc.act(&obs);
    assert_eq!(mpc.fallbacks(), 1);
    assert!(mpc.plan().is_none());
    assert!(motor < 0.0, "brakes: {motor}");
    // The wheels move back towards straight, no faster than the steering rate.
    let steer = steering * mpc.params().car_max_steer as f32;
    let step = (mpc.params().bounds.max_steer_rate * mpc.params().control_period) as f32;
    assert!(steer < 0.3 && steer >= 0.3 - step - 1e-6, "{steer}");
    assert!(!matches!(
        mpc.last_status(),
        Some(clarabel::solver::SolverStatus::Solved)
    ));
}

#[test]
fn disparity_extender_drives_round_the_circle() {
    let track = circle_track();
    let mut de = DisparityExtender::default();
    drive(&track, &mut de, 300, |_, _| {});
}

#[test]
fn speed_profile_on_a_circle_is_the_lateral_acceleration_limit() {
    let track = circle_track();
    let params = SpeedProfileParams::default();
    let profile = SpeedProfile::new(&track.centreline, &params);
    // Constant curvature: v = sqrt(a_lat R) = 5 m/s for R = 5 m and 5 m/s², capped at 4.5 m/s.
    let expected = (params.lateral_accel * RADIUS).sqrt().min(params.max_speed);
    for s in [0.0, 7.3, 20.0] {
        let v = profile.at(s);
        assert!((v - expected).abs() < 0.15, "{s}: {v} vs {expected}");
    }
}

#[test]
fn lookahead_point_lies_on_the_circle_of_the_lookahead_distance() {
    let track = circle_track();
    let mut path = ReferencePath::new(track.clone(), &SpeedProfileParams::default());
    let from = racing_sim::glam::Vec2::new(RADIUS - 0.3, 0.1);
    let s0 = path.project(from).s;
    for d in [0.4f32, 1.0, 2.5] {
        let (s, p) = path.lookahead(from, s0, d);
        assert!(
            (p.distance(from) - d).abs() < 1e-3,
            "{d}: {}",
            p.distance(from)
        );
        assert!(s > s0, "ahead of the car");
    }
}
