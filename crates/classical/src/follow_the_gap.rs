//! Follow-the-gap: steer into the widest free gap after blanking a safety bubble around the
//! closest obstacle (the F1TENTH lab formulation; Sezer & Gokasan 2012 for the original method).
//!
//! Per scan: (1) clip ranges to a look-ahead and smooth them with a moving average; (2) find the
//! closest beam in the front arc and zero every beam within a bubble of `bubble_radius` metres
//! around it; (3) find the longest run of beams farther than `gap_threshold`; (4) aim at the
//! deepest beam of that gap, pulled towards the gap centre; (5) steer proportionally to the target
//! angle and choose the speed from the free distance straight ahead and the steering angle.

use racing_sim::vehicle::VehicleParams;
use racing_sim::{Action, Obs, Policy};

use super::SpeedController;

/// Parameters (F1TENTH-typical defaults, tuned on the shipped tracks: with them the driver
/// completes more than one lap in 40 s on Austria, Columbia and Treitlstrasse). The car's
/// steering limit is not a parameter: it is read from its [`VehicleParams`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FollowTheGapParams {
    /// Half-width of the front arc considered (rad). Default 90°.
    pub front_arc: f32,
    /// Ranges are clipped to this look-ahead (m) so that far-away gaps do not dominate.
    /// Default 6.0.
    pub lookahead: f32,
    /// Moving-average window (beams). Default 5.
    pub smoothing: usize,
    /// Safety bubble radius around the closest point (m); at least half the car width (0.155 m)
    /// plus a margin. Default 0.3: larger bubbles blank the whole exit of Treitlstrasse's
    /// narrow hairpin (0.35 m already crashes there).
    pub bubble_radius: f32,
    /// Beams nearer than this (m) do not belong to a gap. Default 1.0.
    pub gap_threshold: f32,
    /// Weight of the gap centre against the deepest beam when choosing the target (0 = deepest
    /// beam, 1 = gap centre). Default 0.5.
    pub centre_weight: f32,
    /// Steering command per radian of target angle, in units of the full steering range.
    /// Default 1.6.
    pub steering_gain: f32,
    /// Field of view of the scan (rad): must match the sensor. Default 270°.
    pub fov: f32,
    /// Slowest target speed (m/s). Default 1.5.
    pub min_speed: f32,
    /// Fastest target speed (m/s). Default 4.5.
    pub max_speed: f32,
    /// Deceleration assumed when choosing the speed from the free distance ahead (m/s²): the car
    /// drives no faster than it can stop within that distance minus `stop_margin`. Default 3.0.
    pub braking: f32,
    /// Distance kept in reserve when braking (m). Default 0.6.
    pub stop_margin: f32,
    /// Half-width of the cone straight ahead whose nearest return is the free distance (rad).
    /// Default 10°.
    pub ahead_cone: f32,
    /// The speed loop.
    pub speed: SpeedController,
}

impl Default for FollowTheGapParams {
    fn default() -> Self {
        Self {
            front_arc: 90f32.to_radians(),
            lookahead: 6.0,
            smoothing: 5,
            bubble_radius: 0.3,
            gap_threshold: 1.0,
            centre_weight: 0.5,
            steering_gain: 1.6,
            fov: 270f32.to_radians(),
            min_speed: 1.5,
            max_speed: 4.5,
            braking: 3.0,
            stop_margin: 0.6,
            ahead_cone: 10f32.to_radians(),
            speed: SpeedController::default(),
        }
    }
}

/// The follow-the-gap driver.
#[derive(Clone, Debug)]
pub struct FollowTheGap {
    params: FollowTheGapParams,
    vehicle: VehicleParams,
    work: Vec<f32>,
    smoothed: Vec<f32>,
}

impl FollowTheGap {
    /// A driver of the default car with the given parameters.
    pub fn new(params: FollowTheGapParams) -> Self {
        Self {
            params,
            vehicle: VehicleParams::default(),
            work: Vec::new(),
            smoothed: Vec::new(),
        }
    }

    /// The same driver for the car `vehicle` (its steering limit, which scales the steering
    /// command).
    pub fn with_vehicle(mut self, vehicle: &VehicleParams) -> Self {
        self.vehicle = vehicle.clone();
        self
    }

    /// The parameters.
    pub fn params(&self) -> &FollowTheGapParams {
        &self.params
    }

    /// The car driven.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The steering target for a scan: `(target angle (rad), free distance ahead (m))`.
    pub fn target(&mut self, scan: &[f32]) -> (f32, f32) {
        let p = &self.params;
        let n = scan.len();
        if n < 2 {
            return (0.0, 0.0);
        }
        let increment = p.fov / (n - 1) as f32;
        let angle = |i: usize| -0.5 * p.fov + i as f32 * increment;
        let first = ((0.5 * p.fov - p.front_arc) / increment).ceil().max(0.0) as usize;
        let last = (n - 1).min(((0.5 * p.fov + p.front_arc) / increment).floor() as usize);

        // (1) Clip and smooth (NaN from a real sensor means no return: treat as far).
        self.work.clear();
        self.work.extend(scan.iter().map(|&r| {
            if r.is_finite() {
                r.clamp(0.0, p.lookahead)
            } else {
                p.lookahead
            }
        }));
        let half = p.smoothing / 2;
        self.smoothed.clear();
        self.smoothed.extend((0..n).map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half).min(n - 1));
            self.work[lo..=hi].iter().sum::<f32>() / (hi - lo + 1) as f32
        }));
        // The free distance straight ahead: the nearest raw return in a narrow cone.
        let cone = (p.ahead_cone / increment).round() as usize;
        let ahead = scan[(n / 2).saturating_sub(cone)..=(n / 2 + cone).min(n - 1)]
            .iter()
            .map(|&r| if r.is_finite() { r } else { f32::INFINITY })
            .fold(f32::INFINITY, f32::min);
        let r = &mut self.smoothed[first..=last];

        // (2) Safety bubble around the closest beam, converted from metres to beams.
        let (closest, closest_range) =
            r.iter()
                .copied()
                .enumerate()
                .fold(
                    (0, f32::INFINITY),
                    |best, (i, v)| if v < best.1 { (i, v) } else { best },
                );
        let bubble = (p.bubble_radius / closest_range.max(1e-3)).atan() / increment;
        let bubble = bubble.ceil() as usize;
        let lo = closest.saturating_sub(bubble);
        let hi = (closest + bubble).min(r.len() - 1);
        r[lo..=hi].fill(0.0);

        // (3) Longest run of free beams.
        let (mut best_start, mut best_len, mut run_start) = (0, 0, None);
        for i in 0..=r.len() {
            let free = i < r.len() && r[i] > p.gap_threshold;
            match (free, run_start) {
                (true, None) => run_start = Some(i),
                (false, Some(s)) => {
                    if i - s > best_len {
                        (best_start, best_len) = (s, i - s);
                    }
                    run_start = None;
                }
                _ => {}
            }
        }
        if best_len == 0 {
            // Boxed in: head for the single deepest beam.
            let deepest = r
                .iter()
                .enumerate()
                .fold(0, |b, (i, &v)| if v > r[b] { i } else { b });
            return (angle(first + deepest), ahead);
        }

        // (4) Deepest beam in the gap (ties: nearest to the gap centre), pulled to the centre.
        let gap = &r[best_start..best_start + best_len];
        let centre = best_len as f32 / 2.0;
        let deepest = gap.iter().enumerate().fold(0usize, |b, (i, &v)| {
            let closer = (i as f32 - centre).abs() < (b as f32 - centre).abs();
            if v > gap[b] || (v == gap[b] && closer) {
                i
            } else {
                b
            }
        });
        let target = deepest as f32 + p.centre_weight * (centre - deepest as f32);
        let index = first + best_start + target.round() as usize;
        (angle(index.min(n - 1)), ahead)
    }
}

impl Default for FollowTheGap {
    fn default() -> Self {
        Self::new(FollowTheGapParams::default())
    }
}

impl Policy for FollowTheGap {
    fn name(&self) -> &str {
        "follow_the_gap"
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let (target, ahead) = self.target(&obs.scan);
        let p = &self.params;
        let steering = (p.steering_gain * target / self.vehicle.max_steer).clamp(-1.0, 1.0);
        // (5) No faster than the car can stop in the free distance ahead, slower in tight turns.
        let stoppable = (2.0 * p.braking * (ahead - p.stop_margin).max(0.0)).sqrt();
        let turn = 1.0 - 0.5 * steering.abs();
        let target_speed = (stoppable * turn).clamp(p.min_speed, p.max_speed);
        let motor = p.speed.motor(target_speed, obs.velocity.speed());
        [motor, steering]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corridor_scan(left_open: bool) -> Vec<f32> {
        // A wall 1 m away everywhere except an opening on one side, between 30° and 60°.
        (0..1080)
            .map(|i| {
                let a = (-135.0 + i as f32 * 270.0 / 1079.0).to_radians();
                let opening = if left_open {
                    30f32..60.0
                } else {
                    -60f32..-30.0
                };
                if opening.contains(&a.to_degrees()) {
                    10.0
                } else {
                    1.0
                }
            })
            .collect()
    }

    #[test]
    fn steers_towards_the_gap() {
        let mut ftg = FollowTheGap::default();
        let (left, _) = ftg.target(&corridor_scan(true));
        let (right, _) = ftg.target(&corridor_scan(false));
        assert!(
            left > 20f32.to_radians() && left < 70f32.to_radians(),
            "{left}"
        );
        assert!(
            right < -20f32.to_radians() && right > -70f32.to_radians(),
            "{right}"
        );
    }

    #[test]
    fn open_road_goes_straight() {
        let mut ftg = FollowTheGap::default();
        let (target, ahead) = ftg.target(&vec![15.0; 1080]);
        assert!(target.abs() < 0.05, "{target}");
        assert_eq!(ahead, 15.0);
    }

    #[test]
    fn nan_ranges_count_as_free() {
        let mut ftg = FollowTheGap::default();
        let mut scan = vec![15.0; 1080];
        scan[540] = f32::NAN;
        let (target, _) = ftg.target(&scan);
        assert!(target.is_finite());
    }
}
