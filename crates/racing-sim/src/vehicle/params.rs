//! Vehicle parameters: the f1tenth_gym single-track set plus racecar_gym's actuator semantics.

/// Physical and actuator parameters of the 1:10 car.
///
/// Defaults are f1tenth_gym's single-track (bicycle) dynamic model parameters, the best documented
/// F1TENTH vehicle set; the motor mapping follows racecar_gym (velocity-controlled motor, top speed
/// ~5 m/s, negative command brakes to standstill and never reverses).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Tyre-road friction coefficient μ. Default 1.0489.
    pub mu: f32,
    /// Front cornering stiffness coefficient C_Sf (1/rad, normalised by axle load). Default 4.718.
    pub cs_front: f32,
    /// Rear cornering stiffness coefficient C_Sr (1/rad). Default 5.4562.
    pub cs_rear: f32,
    /// Distance from the centre of gravity to the front axle l_f (m). Default 0.15875.
    pub lf: f32,
    /// Distance from the centre of gravity to the rear axle l_r (m). Default 0.17145.
    pub lr: f32,
    /// Height of the centre of gravity h (m), for longitudinal load transfer. Default 0.074.
    pub cg_height: f32,
    /// Mass (kg). Default 3.74.
    pub mass: f32,
    /// Yaw moment of inertia about the centre of gravity (kg m²). Default 0.04712.
    pub inertia: f32,
    /// Maximum steering angle (rad); steering command 1 maps to it. Default 0.4189 (24°).
    pub max_steer: f32,
    /// Maximum steering rate (rad/s). Default 3.2.
    pub max_steer_rate: f32,
    /// Maximum longitudinal acceleration of the motor and of the brakes (m/s²). Default 9.51.
    pub max_accel: f32,
    /// Speed above which the motor is power-limited: the available acceleration falls as
    /// `max_accel · v_switch / v` (m/s). Default 7.319.
    pub v_switch: f32,
    /// Top speed the velocity-controlled motor drives towards at full command (m/s). Default 5.0.
    pub top_speed: f32,
    /// Below this speed the kinematic single-track model is used, as the dynamic model is singular
    /// at standstill (m/s). Default 0.5.
    pub kinematic_below: f32,
    /// Body length (m), for the collision box. Default 0.58.
    pub length: f32,
    /// Body width (m), for the collision box. Default 0.31.
    pub width: f32,
    /// LiDAR position ahead of the centre of gravity (m). racecar_gym mounts it 0.265 m ahead of
    /// the rear axle, i.e. 0.265 − l_r ahead of the CoG. Default 0.09355.
    pub lidar_offset: f32,
}

impl Default for VehicleParams {
    fn default() -> Self {
        let lr = 0.17145;
        Self {
            mu: 1.0489,
            cs_front: 4.718,
            cs_rear: 5.4562,
            lf: 0.15875,
            lr,
            cg_height: 0.074,
            mass: 3.74,
            inertia: 0.04712,
            max_steer: 0.4189,
            max_steer_rate: 3.2,
            max_accel: 9.51,
            v_switch: 7.319,
            top_speed: 5.0,
            kinematic_below: 0.5,
            length: 0.58,
            width: 0.31,
            lidar_offset: 0.265 - lr,
        }
    }
}

impl VehicleParams {
    /// Wheelbase l_f + l_r (m).
    pub fn wheelbase(&self) -> f32 {
        self.lf + self.lr
    }
}
