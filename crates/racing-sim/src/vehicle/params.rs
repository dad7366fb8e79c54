//! Vehicle parameters: two named cars, and the overlay that reads a config onto one of them.
//!
//! - [`VehiclePreset::RacecarGym`] (the default): racecar_gym's PyBullet racecar, the car the
//!   paper's numbers come from, identified from its recorded responses (`docs/fidelity.md`,
//!   `cargo xtask fidelity fit`): 3.8 m/s top speed, 0.21 rad steering lock behind a first-order
//!   servo, saturating tyres (about 0.35 g of lateral grip), rolling drag.
//! - [`VehiclePreset::F1tenthGym`]: f1tenth_gym's single-track parameters with racecar_gym's
//!   actuator semantics, the car of this simulator's first version (5 m/s, 0.42 rad, linear tyres).
//!
//! A config's `[env.vehicle]` table names a `preset` (default `racecar_gym`) and overrides any of
//! its fields; a resolved config records the preset and every value.

use serde::{Deserialize, Serialize};

/// A named set of vehicle parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehiclePreset {
    /// racecar_gym's racecar as identified against PyBullet (the default).
    #[default]
    RacecarGym,
    /// f1tenth_gym's single-track parameters (the first car of this simulator).
    F1tenthGym,
}

impl VehiclePreset {
    /// The preset's parameters.
    pub fn params(self) -> VehicleParams {
        match self {
            VehiclePreset::RacecarGym => racecar_gym(),
            VehiclePreset::F1tenthGym => f1tenth_gym(),
        }
    }
}

/// Declares [`VehicleParams`] and its all-optional overlay once, from one field list, so that the
/// two cannot drift apart.
macro_rules! vehicle_params {
    ($($(#[$doc:meta])* $name:ident: $ty:ty,)*) => {
        /// Physical and actuator parameters of the 1:10 car.
        ///
        /// Deserialising starts from the named [`VehicleParams::preset`] and overrides the fields
        /// present, so a config lists only what it changes.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(from = "VehicleOverlay")]
        pub struct VehicleParams {
            /// The preset the other fields started from. Default `racecar_gym`.
            pub preset: VehiclePreset,
            $($(#[$doc])* pub $name: $ty,)*
        }

        /// A `[env.vehicle]` table as written: a preset and the fields it overrides.
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct VehicleOverlay {
            preset: Option<VehiclePreset>,
            $($name: Option<$ty>,)*
        }

        impl From<VehicleOverlay> for VehicleParams {
            fn from(o: VehicleOverlay) -> Self {
                let mut p = o.preset.unwrap_or_default().params();
                $(if let Some(v) = o.$name { p.$name = v; })*
                p
            }
        }
    };
}

vehicle_params! {
    /// Tyre-road friction coefficient μ, scaling the cornering stiffnesses.
    mu: f32,
    /// Front cornering stiffness coefficient C_Sf (1/rad, normalised by axle load).
    cs_front: f32,
    /// Rear cornering stiffness coefficient C_Sr (1/rad).
    cs_rear: f32,
    /// Peak lateral tyre force per unit axle load. 0 = linear tyres without a limit (f1tenth_gym);
    /// otherwise the force is `grip · F_z · tanh(μ C α / grip)`, linear for small slip.
    lateral_grip: f32,
    /// Share of the longitudinal (drive and brake) force on the front axle: 0.5 for racecar_gym's
    /// four-wheel drive. It only matters with `lateral_grip` (the friction circle) or
    /// `front_force_on_wheel_axis` (a steered front wheel pushes sideways).
    drive_front_share: f32,
    /// Whether the front tyre force acts along the steered wheel's axis, so that cornering costs
    /// speed (`−F_yf sin δ` longitudinally). False is CommonRoad's single-track model, where it acts
    /// across the body.
    front_force_on_wheel_axis: bool,
    /// Curvature gain per m/s² of acceleration above `traction_turn_onset` in the kinematic
    /// regime (`dynamics::traction_turn`); 0 = the geometry alone.
    traction_turn_gain: f32,
    /// Acceleration (m/s²) above which hard traction tightens the turn.
    traction_turn_onset: f32,
    /// Distance from the centre of gravity to the front axle l_f (m).
    lf: f32,
    /// Distance from the centre of gravity to the rear axle l_r (m).
    lr: f32,
    /// Height of the centre of gravity h (m), for longitudinal load transfer.
    cg_height: f32,
    /// Mass (kg).
    mass: f32,
    /// Yaw moment of inertia about the centre of gravity (kg m²).
    inertia: f32,
    /// Maximum steering angle (rad); steering command 1 maps to it.
    max_steer: f32,
    /// Maximum steering rate (rad/s).
    max_steer_rate: f32,
    /// Time constant of the steering servo's first-order lag (s); 0 = none, the wheel moves at
    /// `max_steer_rate` until it reaches the target. PyBullet's position control closes a tenth of
    /// the error per 0.01 s step: τ = −0.01 / ln 0.9 = 0.0949 s.
    steer_lag: f32,
    /// Time constant (s) with which the tyres' wheel angle follows the servo's above
    /// `kinematic_below`; 0 = at once. PyBullet's car turns about 40 ms behind a single-track
    /// model with a lag-free tyre (yaw rate against the commands of a closed-loop driver and of
    /// 2 Hz steering sines, `cargo xtask fidelity closed-loop`): its tyres and chassis build
    /// their lateral force over time. The kinematic regime below the switch has no tyres to lag.
    tyre_lag: f32,
    /// Motor acceleration at full command before drag (m/s²).
    max_accel: f32,
    /// Fraction of `max_accel` the motor gives at vanishing command: the acceleration at command
    /// `m > 0` is `max_accel · (floor + (1 − floor) m) · (1 − exp(−m / drive_knee))`. 0 with
    /// `drive_knee` 0 is proportional (`m · max_accel`).
    drive_floor: f32,
    /// Command scale over which the motor's acceleration rises from 0 to its floor; 0 = a step.
    drive_knee: f32,
    /// Deceleration of the brakes at full negative command before drag (m/s²); the same
    /// floor-and-knee law as the motor applies to `|m|`.
    max_brake: f32,
    /// Speed above which the motor is power-limited: the available acceleration falls as
    /// `max_accel · v_switch / v` (m/s).
    v_switch: f32,
    /// Top speed the velocity-controlled motor drives towards at full command (m/s); with drag
    /// the car settles below it.
    top_speed: f32,
    /// Rolling drag proportional to speed (1/s): `−drag_linear · v`, with or without throttle.
    drag_linear: f32,
    /// Drag proportional to the speed squared (1/m): `−drag_quadratic · v²`.
    drag_quadratic: f32,
    /// Below this speed the kinematic single-track model is used, as the dynamic model is singular
    /// at standstill (m/s).
    kinematic_below: f32,
    /// Whether the kinematic model carries the speed along the path from step to step. False is
    /// the first simulator's approximation, which carried only the forward component and so shed
    /// `1 − cos β` of the speed every step at a large slip angle β.
    kinematic_path_speed: bool,
    /// Body length (m), for the collision box.
    length: f32,
    /// Body width (m), for the collision box.
    width: f32,
    /// Centre of the collision box ahead of the centre of gravity (m).
    body_offset: f32,
    /// LiDAR position ahead of the centre of gravity (m).
    lidar_offset: f32,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehiclePreset::default().params()
    }
}

/// racecar_gym's racecar (`models/vehicles/racecar/racecar.urdf` and `racecar.yml`), its
/// geometry read from the URDF in PyBullet and its responses identified from
/// `experiments/fidelity/data/racecar_gym_responses.json` (`cargo xtask fidelity fit`).
fn racecar_gym() -> VehicleParams {
    VehicleParams {
        preset: VehiclePreset::RacecarGym,
        // Fitted to the recorded steady cornering and steering steps, and to the yaw rates of
        // closed-loop drivers' commands (`racecar_gym_closed_loop.json`).
        mu: 1.0,
        cs_front: 44.84,
        cs_rear: 63.01,
        lateral_grip: 0.6997,
        drive_front_share: 0.5,
        front_force_on_wheel_axis: true,
        traction_turn_gain: 4.575,
        traction_turn_onset: 2.820,
        // PyBullet reports the pose of the chassis' inertial frame, 0.2 m ahead of the rear axle
        // (the whole car's centre of mass is within 3 mm of it); the front axle is 0.325 m ahead.
        lf: 0.125,
        lr: 0.2,
        cg_height: 0.053,
        // The sum of the URDF's links and their yaw inertia about the centre of mass.
        mass: 6.39,
        inertia: 0.155,
        // `max_steering_angle` 0.42 × `steering_multiplier` 0.5.
        max_steer: 0.21,
        max_steer_rate: 100.0,
        steer_lag: 0.0949,
        // Fitted with the tyres, on the closed-loop commands' yaw rates as well.
        tyre_lag: 0.0447,
        // Fitted: a torque-limited wheel motor whose small commands still drive hard.
        max_accel: 3.633,
        drive_floor: 0.6988,
        drive_knee: 0.0172,
        max_brake: 1.522,
        v_switch: 100.0,
        // The wheel target 100 rad/s × 0.05 m; drag holds the car near 3.8 m/s.
        top_speed: 5.0,
        drag_linear: 0.4514,
        drag_quadratic: 0.1282,
        kinematic_below: 0.8884,
        kinematic_path_speed: true,
        // The bounding box of the URDF's collision shapes (wheels included).
        length: 0.464,
        width: 0.298,
        body_offset: -0.025,
        // The `laser` link, 0.265 m ahead of the rear axle.
        lidar_offset: 0.065,
    }
}

/// f1tenth_gym's single-track parameters with racecar_gym's actuator semantics.
fn f1tenth_gym() -> VehicleParams {
    let lr = 0.17145;
    VehicleParams {
        preset: VehiclePreset::F1tenthGym,
        mu: 1.0489,
        cs_front: 4.718,
        cs_rear: 5.4562,
        lateral_grip: 0.0,
        drive_front_share: 0.0,
        front_force_on_wheel_axis: false,
        traction_turn_gain: 0.0,
        traction_turn_onset: 0.0,
        lf: 0.15875,
        lr,
        cg_height: 0.074,
        mass: 3.74,
        inertia: 0.04712,
        max_steer: 0.4189,
        max_steer_rate: 3.2,
        steer_lag: 0.0,
        tyre_lag: 0.0,
        max_accel: 9.51,
        drive_floor: 0.0,
        drive_knee: 0.0,
        max_brake: 9.51,
        v_switch: 7.319,
        top_speed: 5.0,
        drag_linear: 0.0,
        drag_quadratic: 0.0,
        kinematic_below: 0.5,
        kinematic_path_speed: false,
        length: 0.58,
        width: 0.31,
        body_offset: 0.0,
        // racecar_gym mounts the LiDAR 0.265 m ahead of the rear axle.
        lidar_offset: 0.265 - lr,
    }
}

impl VehicleParams {
    /// Wheelbase l_f + l_r (m).
    pub fn wheelbase(&self) -> f32 {
        self.lf + self.lr
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_overrides_its_preset() {
        let p: VehicleParams =
            toml::from_str("preset = \"f1tenth_gym\"\nmax_steer = 0.3\n").unwrap();
        assert_eq!(p.preset, VehiclePreset::F1tenthGym);
        assert_eq!(p.max_steer, 0.3);
        assert_eq!(p.mass, 3.74);
        let default: VehicleParams = toml::from_str("").unwrap();
        assert_eq!(default, VehicleParams::default());
        assert_eq!(default.preset, VehiclePreset::RacecarGym);
    }

    #[test]
    fn a_resolved_table_reads_back_to_the_same_params() {
        for preset in [VehiclePreset::RacecarGym, VehiclePreset::F1tenthGym] {
            let p = preset.params();
            let text = toml::to_string(&p).unwrap();
            assert_eq!(toml::from_str::<VehicleParams>(&text).unwrap(), p);
        }
    }

    #[test]
    fn unknown_keys_and_presets_are_named() {
        let e = toml::from_str::<VehicleParams>("top_sped = 3.0").unwrap_err();
        assert!(e.to_string().contains("top_sped"), "{e}");
        let e = toml::from_str::<VehicleParams>("preset = \"kart\"").unwrap_err();
        assert!(e.to_string().contains("kart"), "{e}");
    }
}
