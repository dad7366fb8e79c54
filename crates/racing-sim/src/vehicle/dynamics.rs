//! The single-track (bicycle) model: actuators and tyre forces, free of any physics engine.
//!
//! Lateral tyre forces follow the linear single-track model of f1tenth_gym (CommonRoad "ST"):
//! `F_yf = μ C_Sf F_zf α_f`, `F_yr = μ C_Sr F_zr α_r` with axle loads including longitudinal load
//! transfer, `F_zf = m (g l_r − a h) / L`, `F_zr = m (g l_f + a h) / L`, and slip angles
//! `α_f = δ − β − l_f r / v`, `α_r = −β + l_r r / v`.

use super::params::VehicleParams;

/// Standard gravity (m/s²).
pub const GRAVITY: f32 = 9.81;

/// The car's planar velocity in its own body frame (x forward, y left).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyVelocity {
    /// Forward velocity (m/s).
    pub vx: f32,
    /// Leftward velocity (m/s).
    pub vy: f32,
    /// Yaw rate (rad/s), counter-clockwise positive.
    pub yaw_rate: f32,
}

impl BodyVelocity {
    /// Speed over ground (m/s).
    pub fn speed(&self) -> f32 {
        self.vx.hypot(self.vy)
    }
}

/// The steering actuator: a position servo, rate-limited and (with `steer_lag > 0`) a first-order
/// lag.
///
/// Returns the new steering angle after `dt`, moving towards `command · max_steer`: by the
/// fraction `1 − exp(−dt / steer_lag)` of the remaining error (PyBullet's position control), and
/// never faster than `max_steer_rate`.
pub fn steer_servo(p: &VehicleParams, angle: f32, command: f32, dt: f32) -> f32 {
    let target = command.clamp(-1.0, 1.0) * p.max_steer;
    let max_delta = p.max_steer_rate * dt;
    let error = if p.steer_lag > 0.0 {
        (target - angle) * (1.0 - (-dt / p.steer_lag).exp())
    } else {
        target - angle
    };
    (angle + error.clamp(-max_delta, max_delta)).clamp(-p.max_steer, p.max_steer)
}

/// The share of full force that a command magnitude `m ∈ (0, 1]` gives:
/// `(floor + (1 − floor) m) · (1 − exp(−m / knee))`, or `m` for the proportional law
/// (floor 0, knee 0).
fn command_share(p: &VehicleParams, m: f32) -> f32 {
    let linear = p.drive_floor + (1.0 - p.drive_floor) * m;
    if p.drive_knee > 0.0 {
        linear * (1.0 - (-m / p.drive_knee).exp())
    } else {
        linear
    }
}

/// Drag deceleration at forward speed `vx` (m/s²), positive against the motion.
pub fn drag(p: &VehicleParams, vx: f32) -> f32 {
    let v = vx.max(0.0);
    (p.drag_linear + p.drag_quadratic * v) * v
}

/// Longitudinal acceleration (m/s²) produced by a motor command in `[-1, 1]` at forward speed `vx`,
/// drag included.
///
/// `motor > 0` drives a velocity-controlled motor towards `top_speed` with an acceleration
/// limited to `command_share(motor) · max_accel` (power-limited above `v_switch`); `motor < 0`
/// brakes with `command_share(|motor|) · max_brake` down to standstill, never into reverse
/// (racecar_gym semantics). Drag ([`drag`]) acts in both cases and never reverses the car either.
pub fn motor_accel(p: &VehicleParams, motor: f32, vx: f32, dt: f32) -> f32 {
    let motor = motor.clamp(-1.0, 1.0);
    let resistance = drag(p, vx);
    if motor >= 0.0 {
        let available = if vx > p.v_switch {
            p.max_accel * p.v_switch / vx
        } else {
            p.max_accel
        };
        let share = if motor > 0.0 {
            command_share(p, motor)
        } else {
            0.0
        };
        // The velocity controller reaches the target within one step rather than overshooting it.
        let to_target = (p.top_speed - vx) / dt;
        let drive = (share * available).min(to_target.max(0.0));
        if resistance > 0.0 {
            (drive - resistance).max(-vx.max(0.0) / dt)
        } else {
            drive
        }
    } else {
        let brake = command_share(p, -motor) * p.max_brake + resistance;
        -brake.min(vx.max(0.0) / dt)
    }
}

/// Time derivative of the body-frame velocity under the dynamic single-track model.
///
/// `accel` is the longitudinal acceleration from [`motor_accel`], `steer` the wheel angle δ.
/// With [`VehicleParams::lateral_grip`] each axle carries its share of the longitudinal force
/// ([`VehicleParams::drive_front_share`]) and its lateral force is bounded by what the friction
/// circle leaves, so hard traction lets the rear step out. With
/// [`VehicleParams::front_force_on_wheel_axis`] the front axle's forces act in the steered
/// wheel's frame.
pub fn dynamic_derivative(
    p: &VehicleParams,
    v: BodyVelocity,
    steer: f32,
    accel: f32,
) -> BodyVelocity {
    let wheelbase = p.wheelbase();
    let speed = v.speed().max(1e-3);
    let beta = v.vy.atan2(v.vx.max(1e-3));
    let alpha_front = steer - beta - p.lf * v.yaw_rate / speed;
    let alpha_rear = -beta + p.lr * v.yaw_rate / speed;
    let load_front = p.mass * (GRAVITY * p.lr - accel * p.cg_height) / wheelbase;
    let load_rear = p.mass * (GRAVITY * p.lf + accel * p.cg_height) / wheelbase;
    let push_front = p.drive_front_share * p.mass * accel;
    let push_rear = p.mass * accel - push_front;
    let force_front = tyre_force(p, p.cs_front, load_front, push_front, alpha_front);
    let force_rear = tyre_force(p, p.cs_rear, load_rear, push_rear, alpha_rear);
    // The front axle's forces in the body frame: its lateral force, and the longitudinal force
    // it adds beyond `push_front` (which `accel` already counts).
    let (front_lateral, front_extra) = if p.front_force_on_wheel_axis {
        let (s, c) = steer.sin_cos();
        (
            force_front * c + push_front * s,
            push_front * (c - 1.0) - force_front * s,
        )
    } else {
        (force_front, 0.0)
    };
    // Body-frame Newton–Euler: the frame rotates with the car, hence the Coriolis terms.
    BodyVelocity {
        vx: accel + front_extra / p.mass + v.vy * v.yaw_rate,
        vy: (front_lateral + force_rear) / p.mass - v.vx * v.yaw_rate,
        yaw_rate: (p.lf * front_lateral - p.lr * force_rear) / p.inertia,
    }
}

/// The wheel angle the tyres act on after one step of `dt`: `tyre` moving towards the servo's
/// `steer` with time constant [`VehicleParams::tyre_lag`] at or above `kinematic_below`, and
/// `steer` itself below it (the kinematic model has no tyres) or without a lag.
pub fn tyre_lagged(p: &VehicleParams, tyre: f32, steer: f32, speed: f32, dt: f32) -> f32 {
    if p.tyre_lag > 0.0 && speed >= p.kinematic_below {
        tyre + (1.0 - (-dt / p.tyre_lag).exp()) * (steer - tyre)
    } else {
        steer
    }
}

/// Lateral force of one axle (N): linear in the slip angle, `μ C F_z α`, or with
/// [`VehicleParams::lateral_grip`] saturating smoothly at what the friction circle
/// `grip · F_z` leaves beside the longitudinal force `push`.
fn tyre_force(p: &VehicleParams, stiffness: f32, load: f32, push: f32, slip: f32) -> f32 {
    let linear = p.mu * stiffness * load * slip;
    if p.lateral_grip > 0.0 {
        let circle = p.lateral_grip * load.max(0.0);
        let limit = (circle * circle - push * push).max(0.0).sqrt();
        if limit > 1e-6 {
            limit * (linear / limit).tanh()
        } else {
            0.0
        }
    } else {
        linear
    }
}

/// RK4 sub-steps that keep the dynamic model stable at `speed`: the tyre forces' stiffest mode
/// is about `μ C g / v` (lateral) or `μ (l_f² C_f + l_r² C_r) m g / (2 I v)` (yaw, half the
/// weight on each axle), and classical
/// RK4 is stable for `λ dt < 2.78`; one sub-step above `kinematic_below` for the f1tenth_gym car.
fn substeps(p: &VehicleParams, speed: f32, dt: f32) -> u32 {
    let stiffness = p.cs_front.max(p.cs_rear);
    let lateral = p.mu * stiffness * GRAVITY;
    let yaw = p.mu * (p.lf * p.lf * p.cs_front + p.lr * p.lr * p.cs_rear) * p.mass * GRAVITY
        / (p.inertia * 2.0);
    let lambda = lateral.max(yaw) / speed.max(1e-3);
    ((lambda * dt / 2.5).ceil() as u32).clamp(1, 16)
}

/// Advances the body-frame velocity by `dt` with the dynamic model (classical RK4), as
/// f1tenth_gym does; the tyre forces are stiff at low speed, where explicit Euler would ring.
pub fn dynamic_step(
    p: &VehicleParams,
    v: BodyVelocity,
    steer: f32,
    accel: f32,
    dt: f32,
) -> BodyVelocity {
    let n = substeps(p, v.speed(), dt);
    if n == 1 {
        return rk4_step(p, v, steer, accel, dt);
    }
    let h = dt / n as f32;
    (0..n).fold(v, |v, _| rk4_step(p, v, steer, accel, h))
}

/// One classical RK4 step of [`dynamic_derivative`].
fn rk4_step(p: &VehicleParams, v: BodyVelocity, steer: f32, accel: f32, dt: f32) -> BodyVelocity {
    let add = |a: BodyVelocity, b: BodyVelocity, s: f32| BodyVelocity {
        vx: a.vx + s * b.vx,
        vy: a.vy + s * b.vy,
        yaw_rate: a.yaw_rate + s * b.yaw_rate,
    };
    let k1 = dynamic_derivative(p, v, steer, accel);
    let k2 = dynamic_derivative(p, add(v, k1, 0.5 * dt), steer, accel);
    let k3 = dynamic_derivative(p, add(v, k2, 0.5 * dt), steer, accel);
    let k4 = dynamic_derivative(p, add(v, k3, dt), steer, accel);
    BodyVelocity {
        vx: v.vx + dt / 6.0 * (k1.vx + 2.0 * k2.vx + 2.0 * k3.vx + k4.vx),
        vy: v.vy + dt / 6.0 * (k1.vy + 2.0 * k2.vy + 2.0 * k3.vy + k4.vy),
        yaw_rate: v.yaw_rate
            + dt / 6.0 * (k1.yaw_rate + 2.0 * k2.yaw_rate + 2.0 * k3.yaw_rate + k4.yaw_rate),
    }
}

/// Advances the body-frame velocity by `dt` with the kinematic single-track model, used below
/// [`VehicleParams::kinematic_below`]: no tyre slip, the velocity points along the slip angle
/// `β = atan(tan δ · l_r / L)` and the yaw rate follows the steering geometry, its curvature
/// scaled by [`traction_turn`].
pub fn kinematic_step(
    p: &VehicleParams,
    v: BodyVelocity,
    steer: f32,
    accel: f32,
    dt: f32,
) -> BodyVelocity {
    // The speed along the path: with a large slip angle the forward component alone sheds a
    // fraction `1 − cos β` of it every step.
    let along = if p.kinematic_path_speed {
        v.vx.signum() * v.speed()
    } else {
        v.vx
    };
    let speed = (along + accel * dt).max(0.0);
    let tan = steer.tan() * traction_turn(p, accel);
    let beta = (tan * p.lr / p.wheelbase()).atan();
    BodyVelocity {
        vx: speed * beta.cos(),
        vy: speed * beta.sin(),
        yaw_rate: speed * beta.cos() * tan / p.wheelbase(),
    }
}

/// How much tighter than its geometry the car turns while it accelerates hard:
/// `1 + traction_turn_gain · max(0, a − traction_turn_onset)`. PyBullet's four-wheel-drive
/// racecar, at full throttle from rest, turns up to three times tighter than `tan δ / L` with its
/// rear rolling; at a crawl, or once the drive fades near top speed, it follows the geometry
/// (`docs/fidelity.md`). 1 for the f1tenth_gym car.
pub fn traction_turn(p: &VehicleParams, accel: f32) -> f32 {
    if p.traction_turn_gain > 0.0 {
        1.0 + p.traction_turn_gain * (accel - p.traction_turn_onset).max(0.0)
    } else {
        1.0
    }
}

/// One step of the vehicle model: the kinematic model at low speed, the dynamic one above.
pub fn velocity_step(
    p: &VehicleParams,
    v: BodyVelocity,
    steer: f32,
    accel: f32,
    dt: f32,
) -> BodyVelocity {
    if v.speed() < p.kinematic_below {
        kinematic_step(p, v, steer, accel, dt)
    } else {
        dynamic_step(p, v, steer, accel, dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::VehiclePreset;

    fn f1tenth() -> VehicleParams {
        VehiclePreset::F1tenthGym.params()
    }

    #[test]
    fn steering_servo_is_rate_limited() {
        let p = f1tenth();
        let a = steer_servo(&p, 0.0, 1.0, 0.01);
        assert!((a - 0.032).abs() < 1e-6);
        let mut angle = 0.0;
        for _ in 0..100 {
            angle = steer_servo(&p, angle, 1.0, 0.01);
        }
        assert!((angle - p.max_steer).abs() < 1e-6);
    }

    #[test]
    fn lagged_servo_closes_a_tenth_of_the_error_per_pybullet_step() {
        let p = VehicleParams::default();
        let mut angle = 0.0;
        let mut expected = 0.0f32;
        for _ in 0..30 {
            angle = steer_servo(&p, angle, -1.0, 0.01);
            expected += 0.1 * (-p.max_steer - expected);
            assert!((angle - expected).abs() < 2e-4, "{angle} vs {expected}");
        }
    }

    #[test]
    fn the_tyre_lag_delays_the_turn_in_above_the_kinematic_switch_only() {
        let p = VehicleParams::default();
        assert!(p.tyre_lag > 0.0);
        let dt = 0.01;
        // At speed the tyres close 1 − e^(−dt/τ) of the gap per step, and reach the servo's
        // angle within a few time constants.
        let fast = 3.0;
        let mut tyre = 0.0;
        tyre = tyre_lagged(&p, tyre, 0.2, fast, dt);
        assert!((tyre - 0.2 * (1.0 - (-dt / p.tyre_lag).exp())).abs() < 1e-6);
        for _ in 0..100 {
            tyre = tyre_lagged(&p, tyre, 0.2, fast, dt);
        }
        assert!((tyre - 0.2).abs() < 1e-4);
        // Below the kinematic switch there are no tyres to lag: the geometry turns at once.
        assert_eq!(tyre_lagged(&p, 0.0, 0.2, 0.5 * p.kinematic_below, dt), 0.2);
        let none = VehicleParams {
            tyre_lag: 0.0,
            ..p.clone()
        };
        assert_eq!(tyre_lagged(&none, 0.0, 0.2, fast, dt), 0.2);
    }

    #[test]
    fn motor_reaches_top_speed_and_brakes_never_reverse() {
        let p = f1tenth();
        let mut v = 0.0;
        for _ in 0..1000 {
            v += motor_accel(&p, 1.0, v, 0.01) * 0.01;
        }
        assert!((v - p.top_speed).abs() < 1e-3, "{v}");
        for _ in 0..1000 {
            v += motor_accel(&p, -1.0, v, 0.01) * 0.01;
        }
        assert!(v.abs() < 1e-5, "{v}");
    }

    #[test]
    fn drag_holds_the_racecar_below_its_wheel_target_and_never_reverses_it() {
        let p = VehicleParams::default();
        let mut v = 0.0;
        for _ in 0..2000 {
            v += motor_accel(&p, 1.0, v, 0.01) * 0.01;
        }
        // Terminal speed: max_accel = drag(v).
        assert!((drag(&p, v) - p.max_accel).abs() < 1e-3, "{v}");
        assert!(v < p.top_speed - 0.5, "{v}");
        for motor in [0.0, -0.1, -1.0] {
            let mut u = v;
            for _ in 0..2000 {
                u += motor_accel(&p, motor, u, 0.01) * 0.01;
                assert!(u >= -1e-6, "{motor}: {u}");
            }
            assert!(u < 0.05, "{motor}: {u}");
        }
    }

    #[test]
    fn small_commands_still_drive_the_racecar() {
        // racecar_gym's motor: 0.02 of the command already gives over half the full-scale drive.
        let p = VehicleParams::default();
        let share = |m: f32| motor_accel(&p, m, 0.0, 0.01) / p.max_accel;
        assert!(
            share(0.02) > 0.35 && share(0.02) < share(0.1),
            "{}",
            share(0.02)
        );
        assert!((share(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(share(0.0), 0.0);
    }

    #[test]
    fn steady_cornering_matches_kinematic_radius_at_moderate_speed() {
        // At 2 m/s with a small steering angle the car is close to neutral steer: the turn radius
        // is near L / tan δ.
        for p in [f1tenth(), VehicleParams::default()] {
            let steer = 0.05;
            let mut v = BodyVelocity {
                vx: 2.0,
                vy: 0.0,
                yaw_rate: 0.0,
            };
            for _ in 0..500 {
                v = dynamic_step(&p, v, steer, 0.0, 0.01);
            }
            let radius = v.speed() / v.yaw_rate;
            let kinematic = p.wheelbase() / steer.tan();
            assert!(
                (radius - kinematic).abs() / kinematic < 0.15,
                "{:?}: {radius} vs {kinematic}",
                p.preset
            );
        }
    }

    #[test]
    fn saturating_tyres_bound_the_lateral_acceleration() {
        let p = VehicleParams::default();
        let mut v = BodyVelocity {
            vx: 3.5,
            vy: 0.0,
            yaw_rate: 0.0,
        };
        // Steady cornering at a speed the motor holds.
        for k in 0..500 {
            v = dynamic_step(&p, v, p.max_steer, 0.0, 0.01);
            assert!(
                v.vx.is_finite() && v.yaw_rate.is_finite(),
                "step {k}: {v:?}"
            );
            v.vx = 3.5;
        }
        let lateral = v.speed() * v.yaw_rate.abs();
        assert!(lateral <= p.lateral_grip * GRAVITY * 1.02, "{lateral}");
        assert!(lateral > 0.8 * p.lateral_grip * GRAVITY, "{lateral}");
    }

    #[test]
    fn dynamic_model_is_stable_just_above_the_kinematic_switch() {
        for p in [f1tenth(), VehicleParams::default()] {
            let mut v = BodyVelocity {
                vx: 0.55,
                vy: 0.1,
                yaw_rate: 1.0,
            };
            for _ in 0..200 {
                v = dynamic_step(&p, v, 0.3, 0.0, 0.01);
                assert!(
                    v.vx.is_finite() && v.vy.abs() < 1.0 && v.yaw_rate.abs() < 5.0,
                    "{v:?}"
                );
            }
        }
    }
}
