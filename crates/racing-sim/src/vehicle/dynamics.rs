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

/// The steering actuator: a rate-limited position servo.
///
/// Returns the new steering angle after `dt`, moving towards `command · max_steer` no faster than
/// `max_steer_rate`.
pub fn steer_servo(p: &VehicleParams, angle: f32, command: f32, dt: f32) -> f32 {
    let target = command.clamp(-1.0, 1.0) * p.max_steer;
    let max_delta = p.max_steer_rate * dt;
    (angle + (target - angle).clamp(-max_delta, max_delta)).clamp(-p.max_steer, p.max_steer)
}

/// Longitudinal acceleration (m/s²) produced by a motor command in `[-1, 1]` at forward speed `vx`.
///
/// `motor ≥ 0` drives a velocity-controlled motor towards `top_speed` with an acceleration
/// limited to `motor · max_accel` (power-limited above `v_switch`); `motor < 0` brakes with
/// `|motor| · max_accel` down to standstill, never into reverse (racecar_gym semantics).
pub fn motor_accel(p: &VehicleParams, motor: f32, vx: f32, dt: f32) -> f32 {
    let motor = motor.clamp(-1.0, 1.0);
    if motor >= 0.0 {
        let available = if vx > p.v_switch {
            p.max_accel * p.v_switch / vx
        } else {
            p.max_accel
        };
        // The velocity controller reaches the target within one step rather than overshooting it.
        let to_target = (p.top_speed - vx) / dt;
        (motor * available).min(to_target.max(0.0))
    } else {
        let brake = -motor * p.max_accel;
        -brake.min(vx.max(0.0) / dt)
    }
}

/// Time derivative of the body-frame velocity under the dynamic single-track model.
///
/// `accel` is the longitudinal acceleration from [`motor_accel`], `steer` the wheel angle δ.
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
    let force_front = p.mu * p.cs_front * load_front * alpha_front;
    let force_rear = p.mu * p.cs_rear * load_rear * alpha_rear;
    // Body-frame Newton–Euler: the frame rotates with the car, hence the Coriolis terms.
    BodyVelocity {
        vx: accel + v.vy * v.yaw_rate,
        vy: (force_front + force_rear) / p.mass - v.vx * v.yaw_rate,
        yaw_rate: (p.lf * force_front - p.lr * force_rear) / p.inertia,
    }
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
/// `β = atan(tan δ · l_r / L)` and the yaw rate follows the steering geometry.
pub fn kinematic_step(
    p: &VehicleParams,
    v: BodyVelocity,
    steer: f32,
    accel: f32,
    dt: f32,
) -> BodyVelocity {
    let speed = (v.vx + accel * dt).max(0.0);
    let beta = (steer.tan() * p.lr / p.wheelbase()).atan();
    BodyVelocity {
        vx: speed * beta.cos(),
        vy: speed * beta.sin(),
        yaw_rate: speed * beta.cos() * steer.tan() / p.wheelbase(),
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

    #[test]
    fn steering_servo_is_rate_limited() {
        let p = VehicleParams::default();
        let a = steer_servo(&p, 0.0, 1.0, 0.01);
        assert!((a - 0.032).abs() < 1e-6);
        let mut angle = 0.0;
        for _ in 0..100 {
            angle = steer_servo(&p, angle, 1.0, 0.01);
        }
        assert!((angle - p.max_steer).abs() < 1e-6);
    }

    #[test]
    fn motor_reaches_top_speed_and_brakes_never_reverse() {
        let p = VehicleParams::default();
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
    fn steady_cornering_matches_kinematic_radius_at_moderate_speed() {
        // At 2 m/s with a small steering angle the car is close to neutral steer: the turn radius
        // is near L / tan δ.
        let p = VehicleParams::default();
        let steer = 0.1;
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
            "{radius} vs {kinematic}"
        );
    }

    #[test]
    fn dynamic_model_is_stable_just_above_the_kinematic_switch() {
        let p = VehicleParams::default();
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
