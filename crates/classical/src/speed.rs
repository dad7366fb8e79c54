//! A proportional speed loop turning a target speed into the motor command.

/// `motor = clamp(gain · (target − speed), −1, 1)`: the motor command is an acceleration
/// request (positive drives, negative brakes), so a P loop on speed suffices.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpeedController {
    /// Motor command per m/s of speed error. Default 0.5.
    pub gain: f32,
}

impl Default for SpeedController {
    fn default() -> Self {
        Self { gain: 0.5 }
    }
}

impl SpeedController {
    /// The motor command that drives `speed` towards `target` (both m/s).
    pub fn motor(&self, target: f32, speed: f32) -> f32 {
        (self.gain * (target - speed)).clamp(-1.0, 1.0)
    }
}
