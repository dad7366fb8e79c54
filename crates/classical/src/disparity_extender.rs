//! Disparity extender: make every depth discontinuity in the scan look as wide as the car, then
//! drive towards the deepest remaining beam (after N. Otterness' UNC F1TENTH driver, 2019).
//!
//! A *disparity* is a pair of neighbouring beams whose ranges differ by more than
//! `disparity_threshold`: the edge of an obstacle or a wall corner. Aiming at a beam just past such
//! an edge would clip the corner, so the nearer range is copied over the beams on the far side
//! for as many beams as cover half the car width plus a tolerance at that distance. Ranges are only
//! ever lowered. The car then steers towards the deepest beam of the front arc, refuses to turn
//! towards a side that is closer than `turn_clearance` (the rear would clip the wall), and picks its
//! speed from the free distance straight ahead.
//!
//! LiDAR-only: it reads [`Obs::scan`] and the speed, never the pose.

use racing_sim::vehicle::VehicleParams;
use racing_sim::{Action, Obs, Policy};

use super::SpeedController;

/// Parameters (F1TENTH-typical defaults, tuned on the shipped tracks). The car's width and
/// steering limit are not parameters: they are read from its [`VehicleParams`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DisparityExtenderParams {
    /// Extra clearance added to half the car's width when extending (m). Default 0.12.
    pub tolerance: f32,
    /// Range jump between neighbouring beams that counts as a disparity (m). Default 0.2.
    pub disparity_threshold: f32,
    /// Half-width of the arc searched for the deepest beam (rad). Default 90°.
    pub front_arc: f32,
    /// Steering command per radian of target angle, in units of the full steering range.
    /// Default 1.0 (steer straight at the target, saturating at the steering limit).
    pub steering_gain: f32,
    /// Do not turn towards a side whose closest return (beams 60°–135° to that side) is nearer
    /// than this (m). Default 0.25.
    pub turn_clearance: f32,
    /// Field of view of the scan (rad): must match the sensor. Default 270°.
    pub fov: f32,
    /// Half-width of the cone (rad) whose closest return is the free distance ahead. Default 3°.
    pub ahead_cone: f32,
    /// Slowest target speed (m/s), at `min_distance` or less ahead. Default 1.5.
    pub min_speed: f32,
    /// Target speed (m/s) at `max_distance` ahead. Default 4.0.
    pub max_speed: f32,
    /// Target speed (m/s) once more than `no_obstacles_distance` is free ahead. Default 5.0.
    pub absolute_max_speed: f32,
    /// Free distance (m) at or below which `min_speed` is used. Default 1.0.
    pub min_distance: f32,
    /// Free distance (m) at which `max_speed` is reached (linear in between). Default 6.0.
    pub max_distance: f32,
    /// Free distance (m) beyond which `absolute_max_speed` is used. Default 9.0.
    pub no_obstacles_distance: f32,
    /// Fraction of the target speed given up at full steering lock. Default 0.4.
    pub turn_slowdown: f32,
    /// The speed loop.
    pub speed: SpeedController,
}

impl Default for DisparityExtenderParams {
    fn default() -> Self {
        Self {
            tolerance: 0.12,
            disparity_threshold: 0.2,
            front_arc: 90f32.to_radians(),
            steering_gain: 1.0,
            turn_clearance: 0.25,
            fov: 270f32.to_radians(),
            ahead_cone: 3f32.to_radians(),
            min_speed: 1.5,
            max_speed: 4.0,
            absolute_max_speed: 5.0,
            min_distance: 1.0,
            max_distance: 6.0,
            no_obstacles_distance: 9.0,
            turn_slowdown: 0.4,
            speed: SpeedController::default(),
        }
    }
}

/// Overwrites `out` with `ranges` after extending every disparity (see the module docs).
///
/// `increment` is the angle between neighbouring beams (rad), `half_width` the half car width plus
/// tolerance (m). Every value of `out` is at most the matching value of `ranges`; non-finite
/// ranges (no return) are treated as `f32::MAX` before extension.
pub fn extend_disparities(
    ranges: &[f32],
    increment: f32,
    half_width: f32,
    threshold: f32,
    out: &mut Vec<f32>,
) {
    let clean = |r: f32| if r.is_finite() { r.max(0.0) } else { f32::MAX };
    out.clear();
    out.extend(ranges.iter().map(|&r| clean(r)));
    let n = ranges.len();
    for i in 0..n.saturating_sub(1) {
        let (a, b) = (clean(ranges[i]), clean(ranges[i + 1]));
        if (a - b).abs() <= threshold {
            continue;
        }
        let near = a.min(b);
        // Beams needed to cover `half_width` at the near range; the asin form stays finite when
        // the obstacle is closer than the half-width itself.
        let angle = 2.0 * (half_width / (2.0 * near.max(1e-3))).min(1.0).asin();
        let count = (angle / increment).ceil() as usize;
        // Extend from the near beam over the far side, reading the original ranges for the
        // detection and only ever lowering the output.
        let indices: Box<dyn Iterator<Item = usize>> = if a < b {
            Box::new(i + 1..(i + 1 + count).min(n))
        } else {
            Box::new((i + 1).saturating_sub(count)..=i)
        };
        for j in indices {
            out[j] = out[j].min(near);
        }
    }
}

/// The disparity-extender driver.
#[derive(Clone, Debug, Default)]
pub struct DisparityExtender {
    params: DisparityExtenderParams,
    vehicle: VehicleParams,
    extended: Vec<f32>,
}

/// What the driver decided for one scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisparityTarget {
    /// Angle of the chosen beam (rad, positive = left).
    pub angle: f32,
    /// Its extended range (m).
    pub range: f32,
    /// Closest return in the cone straight ahead (m).
    pub ahead: f32,
    /// Whether the turn was cancelled because the side towards the target is too close.
    pub blocked_turn: bool,
}

impl DisparityExtender {
    /// A driver of the default car with the given parameters.
    pub fn new(params: DisparityExtenderParams) -> Self {
        Self {
            params,
            vehicle: VehicleParams::default(),
            extended: Vec::new(),
        }
    }

    /// The same driver for the car `vehicle` (its body width, by which disparities are
    /// widened, and its steering limit).
    pub fn with_vehicle(mut self, vehicle: &VehicleParams) -> Self {
        self.vehicle = vehicle.clone();
        self
    }

    /// The parameters.
    pub fn params(&self) -> &DisparityExtenderParams {
        &self.params
    }

    /// The car driven.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The extended ranges of the last scan passed to [`DisparityExtender::target`].
    pub fn extended(&self) -> &[f32] {
        &self.extended
    }

    /// Extends the disparities of `scan` and chooses the target beam.
    pub fn target(&mut self, scan: &[f32]) -> DisparityTarget {
        let p = &self.params;
        let n = scan.len();
        if n < 2 {
            return DisparityTarget {
                angle: 0.0,
                range: 0.0,
                ahead: 0.0,
                blocked_turn: false,
            };
        }
        let increment = p.fov / (n - 1) as f32;
        let angle = |i: usize| -0.5 * p.fov + i as f32 * increment;
        let index = |a: f32| (((a + 0.5 * p.fov) / increment).round().max(0.0) as usize).min(n - 1);
        extend_disparities(
            scan,
            increment,
            0.5 * self.vehicle.width + p.tolerance,
            p.disparity_threshold,
            &mut self.extended,
        );
        let r = &self.extended;

        // Deepest beam of the front arc; ties go to the smallest |angle|.
        let (first, last) = (index(-p.front_arc), index(p.front_arc));
        let mut best = first;
        for i in first..=last {
            if r[i] > r[best] || (r[i] == r[best] && angle(i).abs() < angle(best).abs()) {
                best = i;
            }
        }
        let mut target = angle(best);

        // A side closer than the clearance vetoes turning towards it.
        let side_min = |lo: f32, hi: f32| {
            scan[index(lo)..=index(hi)]
                .iter()
                .filter(|v| v.is_finite())
                .fold(f32::INFINITY, |m, &v| m.min(v))
        };
        let (side_lo, side_hi) = (60f32.to_radians(), 135f32.to_radians());
        let blocked_turn = (target > 0.0 && side_min(side_lo, side_hi) < p.turn_clearance)
            || (target < 0.0 && side_min(-side_hi, -side_lo) < p.turn_clearance);
        if blocked_turn {
            target = 0.0;
        }
        let ahead = side_min(-p.ahead_cone, p.ahead_cone);
        DisparityTarget {
            angle: target,
            range: r[best],
            ahead,
            blocked_turn,
        }
    }

    /// Target speed (m/s) for a free distance `ahead` (m) and a steering command in `[-1, 1]`.
    pub fn target_speed(&self, ahead: f32, steering: f32) -> f32 {
        let p = &self.params;
        let speed = if ahead >= p.no_obstacles_distance {
            p.absolute_max_speed
        } else {
            let t = ((ahead - p.min_distance) / (p.max_distance - p.min_distance)).clamp(0.0, 1.0);
            p.min_speed + t * (p.max_speed - p.min_speed)
        };
        (speed * (1.0 - p.turn_slowdown * steering.abs())).max(p.min_speed)
    }
}

impl Policy for DisparityExtender {
    fn name(&self) -> &str {
        "disparity_extender"
    }

    fn act(&mut self, obs: &Obs) -> Action {
        let t = self.target(&obs.scan);
        let p = &self.params;
        let steering = (p.steering_gain * t.angle / self.vehicle.max_steer).clamp(-1.0, 1.0);
        let target_speed = self.target_speed(t.ahead, steering);
        [
            self.params.speed.motor(target_speed, obs.velocity.speed()),
            steering,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle_of(i: usize) -> f32 {
        (-135.0 + i as f32 * 270.0 / 1079.0).to_radians()
    }

    #[test]
    fn extension_never_raises_ranges_and_covers_the_car() {
        // A wall at 3 m with a pillar at 1 m straight ahead spanning 2°.
        let scan: Vec<f32> = (0..1080)
            .map(|i| {
                if angle_of(i).to_degrees().abs() < 1.0 {
                    1.0
                } else {
                    3.0
                }
            })
            .collect();
        let mut out = Vec::new();
        let inc = 270f32.to_radians() / 1079.0;
        extend_disparities(&scan, inc, 0.3, 0.2, &mut out);
        assert!(out.iter().zip(&scan).all(|(o, s)| o <= s));
        // At 1 m, 0.3 m of extension is ~17° on each side of the pillar.
        let covered: Vec<f32> = (0..1080)
            .filter(|&i| out[i] < 2.0)
            .map(|i| angle_of(i).to_degrees())
            .collect();
        let (lo, hi) = (covered[0], covered[covered.len() - 1]);
        assert!(
            lo < -16.0 && lo > -20.0 && hi > 16.0 && hi < 20.0,
            "{lo} {hi}"
        );
    }

    #[test]
    fn random_scans_are_never_raised() {
        // A deterministic pseudo-random scan (xorshift) with NaN holes.
        let mut x = 0x2545_f491u32;
        let scan: Vec<f32> = (0..1080)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                if x.is_multiple_of(97) {
                    f32::NAN
                } else {
                    (x % 1000) as f32 / 100.0
                }
            })
            .collect();
        let mut out = Vec::new();
        extend_disparities(&scan, 0.0044, 0.3, 0.2, &mut out);
        for (o, s) in out.iter().zip(&scan) {
            assert!(!s.is_finite() || o <= s);
        }
    }

    #[test]
    fn steers_towards_the_gap() {
        // 1 m walls everywhere except an opening between 20° and 70° on one side.
        let scan = |left: bool| -> Vec<f32> {
            (0..1080)
                .map(|i| {
                    let a = angle_of(i).to_degrees() * if left { 1.0 } else { -1.0 };
                    if (20.0..70.0).contains(&a) {
                        10.0
                    } else {
                        1.0
                    }
                })
                .collect()
        };
        let mut de = DisparityExtender::default();
        let left = de.target(&scan(true));
        let right = de.target(&scan(false));
        // The extension keeps the target ~16° (0.275 m at 1 m) away from both edges.
        let (l, r) = (left.angle.to_degrees(), right.angle.to_degrees());
        assert!(l > 35.0 && l < 55.0, "{left:?}");
        assert!(r < -35.0 && r > -55.0, "{right:?}");
    }

    #[test]
    fn a_wider_car_is_kept_further_from_an_edge() {
        // 1 m walls everywhere except an opening between 20° and 70° on the left: the target is
        // the first beam past the extension of the 20° edge, by half the car's width plus the
        // tolerance at 1 m.
        let scan: Vec<f32> = (0..1080)
            .map(|i| {
                if (20.0..70.0).contains(&angle_of(i).to_degrees()) {
                    10.0
                } else {
                    1.0
                }
            })
            .collect();
        let default_car = VehicleParams::default();
        let wide_car = VehicleParams {
            width: 0.5,
            ..default_car.clone()
        };
        let narrow = DisparityExtender::default()
            .target(&scan)
            .angle
            .to_degrees();
        let wide = DisparityExtender::default()
            .with_vehicle(&wide_car)
            .target(&scan)
            .angle
            .to_degrees();
        // 2·asin(h/2) at 1 m: h = 0.275 m gives 15.8°, h = 0.37 m gives 21.3°.
        let extension = |h: f32| 2.0 * (h / 2.0).asin().to_degrees();
        let tol = DisparityExtenderParams::default().tolerance;
        for (got, width) in [(narrow, default_car.width), (wide, wide_car.width)] {
            let expected = 20.0 + extension(0.5 * width + tol);
            assert!((got - expected).abs() < 0.6, "{got} vs {expected}");
        }
    }

    #[test]
    fn a_close_side_blocks_the_turn() {
        // An opening at 20°–70° on the left, but the left wall closes in to 0.2 m beside the car
        // (a gentle ramp from 80° to 100°, so that it is no disparity itself).
        let scan: Vec<f32> = (0..1080)
            .map(|i| {
                let a = angle_of(i).to_degrees();
                match a {
                    a if (20.0..70.0).contains(&a) => 10.0,
                    a if a > 80.0 => (1.0 - 0.04 * (a - 80.0)).max(0.2),
                    _ => 1.0,
                }
            })
            .collect();
        let t = DisparityExtender::default().target(&scan);
        assert!(t.blocked_turn && t.angle == 0.0, "{t:?}");
    }

    #[test]
    fn open_road_is_fast_and_straight() {
        let mut de = DisparityExtender::default();
        let t = de.target(&vec![15.0; 1080]);
        assert!(t.angle.abs() < 0.01, "{t:?}");
        assert_eq!(
            de.target_speed(t.ahead, 0.0),
            de.params().absolute_max_speed
        );
    }
}
