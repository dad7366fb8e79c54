//! The reference caster: parry's BVH-accelerated ray casts on polyline shapes.

use glam::Vec2;
use parry2d::math::Vector;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::Polyline;

use super::LidarParams;

/// Walls as parry polylines; one ray cast per LiDAR ray.
pub struct ParryCaster {
    params: LidarParams,
    walls: Vec<Polyline>,
}

impl ParryCaster {
    /// Builds one polyline shape per closed wall loop.
    pub fn new(params: LidarParams, walls: &[Vec<Vec2>]) -> Self {
        let walls = walls
            .iter()
            .filter(|w| w.len() >= 2)
            .map(|w| {
                let mut v: Vec<Vector> = w.iter().map(|p| Vector::new(p.x, p.y)).collect();
                v.push(v[0]);
                Polyline::new(v, None)
            })
            .collect();
        Self { params, walls }
    }

    /// Exact ranges from a sensor at `origin` heading `yaw`, as [`super::SegmentCaster::scan`].
    ///
    /// Each ray is cast the way the layout says, the way racecar_gym casts it: from
    /// [`LidarParams::cast_start`] along its direction, `range_max` long, reporting
    /// [`LidarParams::range_offset`] plus the distance to the first hit (or `range_max`).
    pub fn scan(&self, origin: Vec2, yaw: f32, out: &mut [f32]) {
        let p = &self.params;
        assert_eq!(out.len(), p.n_rays, "scan buffer length");
        let (start, offset) = (p.cast_start(), p.range_offset());
        for (i, o) in out.iter_mut().enumerate() {
            let (s, c) = (yaw + p.ray_angle(i)).sin_cos();
            let from = origin + start * Vec2::new(c, s);
            let ray = Ray::new(Vector::new(from.x, from.y), Vector::new(c, s));
            *o = offset
                + self
                    .walls
                    .iter()
                    .filter_map(|w| w.cast_local_ray(&ray, p.range_max, false))
                    .fold(p.range_max, f32::min);
        }
    }
}
