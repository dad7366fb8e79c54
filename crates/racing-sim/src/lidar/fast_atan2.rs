//! A branch-light `atan2` accurate to ~1e-5 rad, far below the 4.4e-3 rad ray spacing.

use std::f32::consts::{FRAC_PI_2, PI};

/// `atan2(y, x)` in `(−π, π]` with a maximum error of about 1e-5 rad.
///
/// An odd minimax polynomial approximates `atan` on `[−1, 1]`; the octant is restored with
/// the usual identities. It is several times faster than `f32::atan2`, which matters because the
/// caster evaluates it for every wall vertex in every scan.
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    let ax = x.abs();
    let ay = y.abs();
    let (num, den, swapped) = if ay > ax {
        (ax, ay, true)
    } else {
        (ay, ax, false)
    };
    if den == 0.0 {
        return 0.0;
    }
    let t = num / den;
    let t2 = t * t;
    let mut a = t
        * (0.999_977_26
            + t2 * (-0.332_623_47
                + t2 * (0.193_543_46
                    + t2 * (-0.116_432_87 + t2 * (0.052_653_32 - t2 * 0.011_721_2)))));
    if swapped {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std_atan2_everywhere() {
        let mut worst = 0.0f32;
        for i in 0..3600 {
            let phi = (i as f32 / 3600.0) * 2.0 * PI - PI + 1e-4;
            for r in [1e-3f32, 0.7, 13.0] {
                let (y, x) = (r * phi.sin(), r * phi.cos());
                let err = (fast_atan2(y, x) - y.atan2(x)).abs();
                worst = worst.max(err.min(2.0 * PI - err));
            }
        }
        assert!(worst < 2e-5, "worst error {worst}");
    }
}
