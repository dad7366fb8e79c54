//! The closed centreline: arc length, widths, curvature, projection and interpolation.

use glam::Vec2;

use super::WallIndex;

/// Spacing of the centreline samples (m).
pub const SPACING_M: f32 = 0.1;

/// Curvature is the change of heading across a window of this length (m), centred on each sample.
///
/// A derivative over a window rather than between neighbours keeps the pixel staircase of raster
/// maps out of the curvature (a 5 cm step over 10 cm would read as a 1 m radius). 1 m is shorter
/// than every corner of the shipped tracks, so their radii are only slightly overestimated.
pub const CURVATURE_WINDOW_M: f32 = 1.0;

/// Rays further than this (m) count as "no wall" when measuring widths.
pub const MAX_WIDTH_RAY_M: f32 = 20.0;

/// A closed centreline sampled at (roughly) even arc-length spacing.
#[derive(Clone, Debug)]
pub struct Centreline {
    /// Points in driving order; the loop closes from the last point back to the first.
    pub points: Vec<Vec2>,
    /// Arc length at each point (m), `s[0] = 0`, strictly increasing.
    pub s: Vec<f32>,
    /// Total closed length (m).
    pub length: f32,
    /// Free distance to the wall on the left of the driving direction at each point (m).
    pub width_left: Vec<f32>,
    /// Free distance to the wall on the right at each point (m).
    pub width_right: Vec<f32>,
    /// Signed curvature at each point (1/m, positive = turning left).
    pub curvature: Vec<f32>,
}

/// Where a point projects onto the centreline.
#[derive(Clone, Copy, Debug)]
pub struct Projection {
    /// Arc length of the projection (m), in `[0, length)`.
    pub s: f32,
    /// Index of the segment start point.
    pub index: usize,
    /// Signed lateral offset (m), positive to the left.
    pub lateral: f32,
    /// Centreline heading at the projection (rad).
    pub heading: f32,
}

/// How many segments either side of the hint [`Centreline::project`] searches before it falls
/// back to a global search: 3 m at 0.1 m spacing, far more than a car moves in one control step.
const LOCAL_WINDOW: usize = 30;

impl Centreline {
    /// Builds a centreline from closed-loop `points` in driving order (first point not repeated),
    /// measuring widths against `walls` (rays along the normals, isolated spikes clipped by a
    /// running median over ±0.5 m) and curvature over [`CURVATURE_WINDOW_M`].
    ///
    /// The points are used as given; [`Centreline::from_polyline`] resamples them evenly first.
    pub fn new(points: Vec<Vec2>, walls: &WallIndex) -> Centreline {
        let n = points.len();
        let mut s = Vec::with_capacity(n);
        let mut acc = 0.0f64;
        for k in 0..n {
            s.push(acc as f32);
            acc += points[k].distance(points[(k + 1) % n]) as f64;
        }
        let tangents = tangents(&points);
        let (mut width_left, mut width_right) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for (p, t) in points.iter().zip(&tangents) {
            let normal = t.perp();
            width_left.push(
                walls
                    .ray_distance(*p, normal, MAX_WIDTH_RAY_M)
                    .unwrap_or(MAX_WIDTH_RAY_M),
            );
            width_right.push(
                walls
                    .ray_distance(*p, -normal, MAX_WIDTH_RAY_M)
                    .unwrap_or(MAX_WIDTH_RAY_M),
            );
        }
        let width_left = clip_spikes(&width_left, WIDTH_MEDIAN_HALF);
        let width_right = clip_spikes(&width_right, WIDTH_MEDIAN_HALF);
        let curvature = curvature(&points, acc as f32, CURVATURE_WINDOW_M);
        Centreline {
            points,
            s,
            length: acc as f32,
            width_left,
            width_right,
            curvature,
        }
    }

    /// Builds a centreline from any closed polyline in driving order (a racing line, say):
    /// resampled every [`SPACING_M`] starting at the point of the loop nearest to `start`, which
    /// becomes `s = 0`.
    pub fn from_polyline(points: &[Vec2], start: Vec2, walls: &WallIndex) -> Centreline {
        Centreline::new(resample_closed(points, SPACING_M, start), walls)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Wraps an arc length into `[0, length)`.
    pub fn wrap(&self, s: f32) -> f32 {
        let w = s.rem_euclid(self.length);
        // rem_euclid can return `length` itself for tiny negative inputs through rounding.
        if w >= self.length {
            0.0
        } else {
            w
        }
    }

    /// Segment index and fraction along it for arc length `s` (wrapped).
    fn locate(&self, s: f32) -> (usize, f32) {
        let s = self.wrap(s);
        let k = self.s.partition_point(|&v| v <= s).saturating_sub(1);
        let seg = self.segment_length(k);
        let t = if seg > 0.0 {
            ((s - self.s[k]) / seg).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (k, t)
    }

    fn segment_length(&self, k: usize) -> f32 {
        let next = if k + 1 < self.s.len() {
            self.s[k + 1]
        } else {
            self.length
        };
        next - self.s[k]
    }

    fn lerp_field(&self, field: &[f32], s: f32) -> f32 {
        let (k, t) = self.locate(s);
        field[k] * (1.0 - t) + field[(k + 1) % field.len()] * t
    }

    /// Point on the centreline at arc length `s` (wraps around).
    pub fn point_at(&self, s: f32) -> Vec2 {
        let (k, t) = self.locate(s);
        self.points[k].lerp(self.points[(k + 1) % self.points.len()], t)
    }

    /// Heading (rad) at arc length `s`: the direction of the segment containing `s`.
    pub fn heading_at(&self, s: f32) -> f32 {
        let (k, _) = self.locate(s);
        self.segment_heading(k)
    }

    fn segment_heading(&self, k: usize) -> f32 {
        let d = self.points[(k + 1) % self.points.len()] - self.points[k];
        d.y.atan2(d.x)
    }

    /// Signed curvature (1/m, positive = left turn) at arc length `s`, interpolated.
    pub fn curvature_at(&self, s: f32) -> f32 {
        self.lerp_field(&self.curvature, s)
    }

    /// Free distances `(left, right)` to the walls (m) at arc length `s`, interpolated.
    pub fn widths_at(&self, s: f32) -> (f32, f32) {
        (
            self.lerp_field(&self.width_left, s),
            self.lerp_field(&self.width_right, s),
        )
    }

    /// Projects `p` onto the closest centreline segment.
    ///
    /// With `hint` (the `index` of a previous projection) only segments within 3 m of it are
    /// searched, which costs ~60 distance computations; if the best one lies at the edge of that
    /// window the point has moved further (or jumped) and the whole loop is searched instead.
    pub fn project(&self, p: Vec2, hint: Option<usize>) -> Projection {
        let n = self.points.len();
        let best = match hint {
            Some(h) if n > 2 * LOCAL_WINDOW + 1 => {
                let h = h % n;
                let (mut best_d, mut best_k, mut best_off) = (f32::INFINITY, h, 0usize);
                for off in 0..=2 * LOCAL_WINDOW {
                    let k = (h + n + off - LOCAL_WINDOW) % n;
                    let d = self.segment_distance2(p, k);
                    if d < best_d {
                        (best_d, best_k, best_off) = (d, k, off);
                    }
                }
                if best_off == 0 || best_off == 2 * LOCAL_WINDOW {
                    self.closest_segment(p)
                } else {
                    best_k
                }
            }
            _ => self.closest_segment(p),
        };
        self.projection_on(p, best)
    }

    fn closest_segment(&self, p: Vec2) -> usize {
        (0..self.points.len())
            .min_by(|&a, &b| {
                self.segment_distance2(p, a)
                    .total_cmp(&self.segment_distance2(p, b))
            })
            .unwrap_or(0)
    }

    fn segment_t(&self, p: Vec2, k: usize) -> f32 {
        let a = self.points[k];
        let ab = self.points[(k + 1) % self.points.len()] - a;
        let len2 = ab.length_squared();
        if len2 > 0.0 {
            ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    fn segment_distance2(&self, p: Vec2, k: usize) -> f32 {
        let a = self.points[k];
        let b = self.points[(k + 1) % self.points.len()];
        a.lerp(b, self.segment_t(p, k)).distance_squared(p)
    }

    fn projection_on(&self, p: Vec2, k: usize) -> Projection {
        let a = self.points[k];
        let b = self.points[(k + 1) % self.points.len()];
        let t = self.segment_t(p, k);
        let foot = a.lerp(b, t);
        let dir = (b - a).normalize_or_zero();
        Projection {
            s: self.wrap(self.s[k] + t * self.segment_length(k)),
            index: k,
            lateral: dir.perp_dot(p - foot),
            heading: dir.y.atan2(dir.x),
        }
    }
}

/// Half-window (samples) of the running median that clips width spikes: ±0.5 m.
const WIDTH_MEDIAN_HALF: usize = 5;

/// Replaces each value by the smaller of itself and the running median over `2 * half + 1`
/// samples (circular).
///
/// Where the centreline turns sharply (a V-shaped hairpin), a perpendicular ray can slip past the
/// tip of the inner wall and run on down the track; such isolated spikes would report metres of
/// free space that a car cannot use. Genuine widenings last longer than the window and stay.
fn clip_spikes(values: &[f32], half: usize) -> Vec<f32> {
    let n = values.len();
    if n < 2 * half + 1 {
        return values.to_vec();
    }
    let mut window = Vec::with_capacity(2 * half + 1);
    (0..n)
        .map(|k| {
            window.clear();
            window.extend((0..=2 * half).map(|o| values[(k + n + o - half) % n]));
            window.sort_unstable_by(f32::total_cmp);
            values[k].min(window[half])
        })
        .collect()
}

/// Unit tangents of a closed polyline by central differences.
pub fn tangents(points: &[Vec2]) -> Vec<Vec2> {
    let n = points.len();
    (0..n)
        .map(|k| (points[(k + 1) % n] - points[(k + n - 1) % n]).normalize_or(Vec2::X))
        .collect()
}

/// Resamples a closed polyline at even spacing close to `ds`, starting at the point of the loop
/// nearest to `start` (so that sample 0 lies on the start line).
pub fn resample_closed(points: &[Vec2], ds: f32, start: Vec2) -> Vec<Vec2> {
    let n = points.len();
    let mut cum = Vec::with_capacity(n + 1);
    let mut acc = 0.0f64;
    cum.push(0.0);
    for k in 0..n {
        acc += points[k].distance(points[(k + 1) % n]) as f64;
        cum.push(acc);
    }
    let length = acc;
    if length <= 0.0 {
        return points.to_vec();
    }
    // Arc length of the loop point nearest to `start`.
    let mut s0 = (f32::INFINITY, 0.0f64);
    for k in 0..n {
        let (a, b) = (points[k], points[(k + 1) % n]);
        let ab = b - a;
        let t = if ab.length_squared() > 0.0 {
            ((start - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = a.lerp(b, t).distance_squared(start);
        if d < s0.0 {
            s0 = (d, cum[k] + t as f64 * (cum[k + 1] - cum[k]));
        }
    }
    let m = ((length / ds as f64).round() as usize).max(3);
    let step = length / m as f64;
    let mut out = Vec::with_capacity(m);
    let mut k = 0;
    for i in 0..m {
        let s = (s0.1 + i as f64 * step) % length;
        // Samples wrap once past the end of the loop; restart the segment search there.
        if s < cum[k] {
            k = 0;
        }
        while cum[k + 1] < s {
            k += 1;
        }
        let seg = cum[k + 1] - cum[k];
        let t = if seg > 0.0 {
            ((s - cum[k]) / seg) as f32
        } else {
            0.0
        };
        out.push(points[k].lerp(points[(k + 1) % n], t));
    }
    out
}

/// Circular moving average over `2 * half + 1` samples, applied `passes` times (≈ a Gaussian).
pub fn smooth_closed(points: &[Vec2], half: usize, passes: usize) -> Vec<Vec2> {
    let n = points.len();
    if n == 0 || half == 0 {
        return points.to_vec();
    }
    let half = half.min((n - 1) / 2);
    let mut cur = points.to_vec();
    for _ in 0..passes {
        let mut next = Vec::with_capacity(n);
        // Running sum over the circular window, in f64 so that it does not drift over a lap.
        let (mut sx, mut sy) = (0.0f64, 0.0f64);
        for off in 0..=2 * half {
            let p = cur[(off + n - half) % n];
            sx += p.x as f64;
            sy += p.y as f64;
        }
        let w = (2 * half + 1) as f64;
        for k in 0..n {
            next.push(Vec2::new((sx / w) as f32, (sy / w) as f32));
            let (out, inn) = (cur[(k + n - half) % n], cur[(k + half + 1) % n]);
            sx += inn.x as f64 - out.x as f64;
            sy += inn.y as f64 - out.y as f64;
        }
        cur = next;
    }
    cur
}

/// Signed curvature of an evenly sampled closed loop: heading change across `window` metres
/// divided by the arc length between the two ends.
pub fn curvature(points: &[Vec2], length: f32, window: f32) -> Vec<f32> {
    let n = points.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let ds = length / n as f32;
    let half = ((0.5 * window / ds).round() as usize).clamp(1, (n - 1) / 2);
    let tangents = tangents(points);
    (0..n)
        .map(|k| {
            let (a, b) = (tangents[(k + n - half) % n], tangents[(k + half) % n]);
            a.perp_dot(b).atan2(a.dot(b)) / (2 * half) as f32 / ds
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(r: f32, n: usize) -> Vec<Vec2> {
        (0..n)
            .map(|k| Vec2::from_angle(k as f32 / n as f32 * std::f32::consts::TAU) * r)
            .collect()
    }

    #[test]
    fn circle_curvature_and_projection() {
        let walls = WallIndex::new(&[circle(6.0, 2000), circle(4.0, 2000)]);
        let pts = resample_closed(&circle(5.0, 2000), SPACING_M, Vec2::new(5.0, 0.0));
        let c = Centreline::new(pts, &walls);
        assert!(
            (c.length - std::f32::consts::TAU * 5.0).abs() < 0.02,
            "{}",
            c.length
        );
        assert!(c.curvature.iter().all(|&k| (k - 0.2).abs() < 0.01));
        let (l, r) = c.widths_at(3.0);
        assert!((l - 1.0).abs() < 0.02 && (r - 1.0).abs() < 0.02, "{l} {r}");
        let p = Vec2::new(0.0, 5.5);
        let pr = c.project(p, None);
        assert!(
            (pr.s - c.length / 4.0).abs() < 0.05 && (pr.lateral + 0.5).abs() < 0.01,
            "{pr:?}"
        );
        let pr2 = c.project(p, Some(pr.index + 5));
        assert_eq!(pr2.index, pr.index);
        assert!((c.point_at(c.length + 1e-3) - c.points[0]).length() < 0.01);
    }
}
