//! Closed-loop checks of the classical controllers on a ring track: pure and vector pursuit track
//! a circle of known radius, the MPC keeps every bound at every step, an infeasible MPC problem
//! falls back and is counted, the disparity extender goes round without touching a wall at racing
//! speed, and every controller reads the car it drives from its `VehicleParams`.

use std::sync::Arc;

use classical::{
    DisparityExtender, FollowTheGap, Mpc, MpcParams, PurePursuit, PurePursuitParams, ReferencePath,
    SpeedProfile, SpeedProfileParams, VectorPursuit, VectorPursuitParams,
};
use racing_sim::vehicle::{BodyVelocity, VehicleParams, VehiclePreset};
use racing_sim::{EnvParams, EpisodeMode, Info, Obs, Policy, Pose, RacingEnv, Track};

/// Centreline radius of the test ring (m).
const RADIUS: f32 = 5.0;

/// Free width on each side of the centreline (m).
const HALF_WIDTH: f32 = 1.2;

/// The ring of centreline radius [`RADIUS`] about the origin, [`HALF_WIDTH`] free on each side,
/// starting at (R, 0) heading +y; built once per test binary.
fn ring_track() -> Arc<Track> {
    static TRACK: std::sync::OnceLock<Arc<Track>> = std::sync::OnceLock::new();
    TRACK
        .get_or_init(|| {
            Arc::new(Track::ring(RADIUS - HALF_WIDTH, RADIUS + HALF_WIDTH, 0.05).expect("ring"))
        })
        .clone()
}

/// The car of these checks: f1tenth_gym's, the first car of the simulator, whose grip and
/// braking the drivers' default speed profiles were tuned for. The checks are of the drivers'
/// geometry and control logic; the racecar_gym car's results are `cargo xtask classical`'s.
fn car() -> VehicleParams {
    VehiclePreset::F1tenthGym.params()
}

fn env(track: &Arc<Track>) -> RacingEnv {
    let params = EnvParams {
        vehicle: car(),
        ..EnvParams::default()
    };
    RacingEnv::new(track.clone(), params, EpisodeMode::Eval).expect("env")
}

/// What [`drive`] saw.
struct Drive {
    /// Radii of the rear axle over the last half of the steps (m).
    radii: Vec<f32>,
    /// The environment's diagnostics after the last step.
    info: Info,
}

/// Drives `steps` control steps, calling `check` with the policy and observation before each
/// step; panics on a wall hit.
fn drive<P: Policy>(
    track: &Arc<Track>,
    policy: &mut P,
    steps: usize,
    mut check: impl FnMut(&P, &Obs),
) -> Drive {
    let mut env = env(track);
    let lr = car().lr;
    policy.reset();
    let mut obs = env.reset(Some(0));
    let mut radii = Vec::new();
    let mut info = None;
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
            radii.push(classical::rear_axle(obs.pose, lr).length());
        }
        info = Some(step.info);
    }
    Drive {
        radii,
        info: info.expect("at least one step"),
    }
}

fn slow_profile() -> SpeedProfileParams {
    SpeedProfileParams {
        max_speed: 2.5,
        ..SpeedProfileParams::default()
    }
}

#[test]
fn pure_pursuit_tracks_a_circle_of_known_radius() {
    let track = ring_track();
    let params = PurePursuitParams {
        profile: slow_profile(),
        ..PurePursuitParams::default()
    };
    let mut pp = PurePursuit::new(params, track.clone()).with_vehicle(&car());
    let radii = drive(&track, &mut pp, 400, |_, _| {}).radii;
    // Pure pursuit cuts inside a circle by roughly L_d²/(2R)·(something small); 10 cm covers it.
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.1, "radius error {worst}");
}

#[test]
fn vector_pursuit_tracks_a_circle_of_known_radius() {
    let track = ring_track();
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
    )
    .with_vehicle(&car());
    let radii = drive(&track, &mut vp, 400, |_, _| {}).radii;
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.1, "radius error {worst}");
}

#[test]
fn mpc_respects_every_bound_in_every_step() {
    let track = ring_track();
    // No time limit: on a loaded test machine a 20 ms limit could turn a solve into a fallback.
    let params = MpcParams {
        time_limit: 10.0,
        ..MpcParams::default()
    };
    let mut mpc = Mpc::new(params, track.clone()).with_vehicle(&car());
    let p = mpc.params().clone();
    let b = p.bounds.clone();
    let car = mpc.vehicle().clone();
    let (max_steer, max_steer_rate) = (car.max_steer as f64, car.max_steer_rate as f64);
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
        let rate = max_steer_rate * p.dt + tol;
        for (k, u) in plan.inputs.iter().enumerate() {
            assert!(u[1].abs() <= max_steer + tol, "steer {k}: {u:?}");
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
    })
    .radii;
    assert_eq!(checked, 300);
    assert_eq!(mpc.fallbacks(), 0);
    let worst = radii.iter().map(|r| (r - RADIUS).abs()).fold(0.0, f32::max);
    assert!(worst < 0.3, "radius error {worst}");
    // Every step's computation is recorded (how long they took is for `cargo xtask classical`).
    let stats = mpc.solve_time_stats().expect("timed");
    assert_eq!(stats.count, 300);
}

#[test]
fn an_infeasible_qp_falls_back_to_braking_and_is_counted() {
    let track = ring_track();
    let mut mpc = Mpc::new(MpcParams::default(), track.clone()).with_vehicle(&car());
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
    let steer = steering * mpc.vehicle().max_steer;
    let step = mpc.vehicle().max_steer_rate * mpc.params().control_period as f32;
    assert!(steer < 0.3 && steer >= 0.3 - step - 1e-6, "{steer}");
    assert!(!matches!(
        mpc.last_status(),
        Some(clarabel::solver::SolverStatus::Solved)
    ));
}

#[test]
fn disparity_extender_laps_the_ring_at_speed_without_a_wall_hit() {
    let track = ring_track();
    let mut de = DisparityExtender::default().with_vehicle(&car());
    // 600 steps of 30 ms: 18 s on the 31.4 m ring. The driver covers 2.03 laps (laps of 9.0 and
    // 8.7 s); at its 1.5 m/s minimum target speed it would cover 0.86, and a driver that stops or
    // turns back fails too.
    let info = drive(&track, &mut de, 600, |_, _| {}).info;
    assert!(info.best_lap_progress >= 1.8, "{info:?}");
    assert!(info.laps >= 1 && info.lap_times[0] < 10.0, "{info:?}");
    assert!(!info.wrong_way, "{info:?}");
}

#[test]
fn speed_profile_on_a_circle_is_the_lateral_acceleration_limit() {
    let track = ring_track();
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
    let track = ring_track();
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

/// Every controller turns its wheel angle into the steering command with the steering limit of
/// the car it drives: a car whose limit is twice the default's gets half the command.
#[test]
fn controllers_scale_steering_by_the_steering_limit_of_their_vehicle() {
    let track = ring_track();
    let default_car = car();
    let wide_lock = VehicleParams {
        max_steer: 2.0 * default_car.max_steer,
        ..default_car.clone()
    };
    // On the centreline, turned 0.3 rad towards the inner wall: every driver steers, and none
    // saturates (the disparity extender would with the car straight, its target the far tangent
    // of the inner wall).
    let start = track.grid_starts[0];
    let mut e = env(&track);
    e.reset(Some(0));
    let obs = e.reset_to(Pose::new(start.x, start.y, start.yaw + 0.3));
    type Build = Box<dyn Fn(&VehicleParams) -> Box<dyn Policy>>;
    let t = track.clone();
    let drivers: [(&str, Build); 5] = [
        (
            "follow_the_gap",
            Box::new(|v| Box::new(FollowTheGap::default().with_vehicle(v))),
        ),
        (
            "disparity_extender",
            Box::new(|v| Box::new(DisparityExtender::default().with_vehicle(v))),
        ),
        ("pure_pursuit", {
            let t = t.clone();
            Box::new(move |v| {
                Box::new(PurePursuit::new(PurePursuitParams::default(), t.clone()).with_vehicle(v))
            })
        }),
        ("vector_pursuit", {
            let t = t.clone();
            Box::new(move |v| {
                let p = VectorPursuitParams::default();
                Box::new(VectorPursuit::new(p, t.clone()).with_vehicle(v))
            })
        }),
        ("mpc", {
            let t = t.clone();
            Box::new(move |v| {
                let p = MpcParams {
                    time_limit: 10.0,
                    ..MpcParams::default()
                };
                Box::new(Mpc::new(p, t.clone()).with_vehicle(v))
            })
        }),
    ];
    for (name, build) in &drivers {
        let [_, steer_default] = build(&default_car).act(&obs);
        let [_, steer_wide] = build(&wide_lock).act(&obs);
        assert!(
            steer_default.abs() > 0.05 && steer_default.abs() < 0.99,
            "{name}: steers, unsaturated: {steer_default}"
        );
        // The MPC's QP bounds move with the limit; inactive, they shift its solution slightly.
        assert!(
            (steer_default - 2.0 * steer_wide).abs() < 1e-3,
            "{name}: {steer_default} vs 2 x {steer_wide}"
        );
    }
}
