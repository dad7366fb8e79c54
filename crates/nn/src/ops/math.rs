//! Scalar helpers shared by several ops. They are branch-free so that elementwise loops over them
//! vectorise; `exp` and `ln(1 + u)` here are polynomials accurate to about 2 ulp, replacing libm
//! calls that do not.

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
// 1.5·2²³: adding and subtracting it rounds an f32 of magnitude < 2²² to the nearest integer.
const ROUND_MAGIC: f32 = 12_582_912.0;
const ROUND_BITS: u32 = 0x4B40_0000;

/// `eˣ`, clamped to the finite range (inputs beyond ±87 saturate to `e^±87`); relative error
/// below 3e-7.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let shifted = x * LOG2E + ROUND_MAGIC;
    let n = shifted - ROUND_MAGIC;
    let r = x - n * LN2_HI - n * LN2_LO;
    // Taylor series of e^r to degree 7 on |r| ≤ ln2/2: truncation error below 1e-8.
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // The low mantissa bits of `shifted` = 1.5·2²³ + n hold n itself (|n| ≤ 127), so the scale
    // 2ⁿ comes from integer ops alone, which vectorise (a float-to-int cast does not, cheaply).
    f32::from_bits(shifted.to_bits().wrapping_sub(ROUND_BITS - 127) << 23) * p
}

/// `eˣ − 1`, accurate near 0 through its Taylor series there.
#[inline(always)]
pub fn exp_m1(x: f32) -> f32 {
    let small = x
        * (1.0
            + x * (0.5
                + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x * (1.0 / 720.0))))));
    if x.abs() < 0.25 {
        small
    } else {
        exp(x) - 1.0
    }
}

/// Logistic sigmoid `1/(1 + e⁻ˣ)`, stable for large |x|.
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// `tanh x = sign(x)·(1 − e^(−2|x|))/(1 + e^(−2|x|))`, with the series near 0.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let e = exp(-2.0 * x.abs());
    let big = (1.0 - e) / (1.0 + e);
    let x2 = x * x;
    let small = x * (1.0 + x2 * (-1.0 / 3.0 + x2 * (2.0 / 15.0 + x2 * (-17.0 / 315.0))));
    let t = if x.abs() < 0.05 { small.abs() } else { big };
    t.copysign(x)
}

/// `ln(1 + eˣ)` without overflow: `max(x, 0) + ln(1 + e^(−|x|))`.
#[inline(always)]
pub fn softplus(x: f32) -> f32 {
    x.max(0.0) + ln_1p_unit(exp(-x.abs()))
}

/// `ln(1 + u)` for `u ∈ [0, 1]`, branch-free (libm's `log1pf` is a call that does not vectorise).
/// With `1 + u = 2ᵉ·m`, `m ∈ (√½, √2]`, `ln(1 + u) = e·ln 2 + 2·atanh(s)` where
/// `s = (m − 1)/(m + 1)` is `u/(2 + u)` (e = 0) or `(u − 1)/(u + 3)` (e = 1), both free of
/// cancellation; `|s| ≤ 0.172`, so the atanh series to `s¹³` is exact to below 1e-12.
#[inline(always)]
fn ln_1p_unit(u: f32) -> f32 {
    let halve = u > std::f32::consts::SQRT_2 - 1.0;
    // One division: pick numerator and denominator first.
    let (num, den) = if halve {
        (u - 1.0, u + 3.0)
    } else {
        (u, 2.0 + u)
    };
    let s = num / den;
    let s2 = s * s;
    let atanh = s
        * (1.0
            + s2 * (1.0 / 3.0
                + s2 * (1.0 / 5.0
                    + s2 * (1.0 / 7.0
                        + s2 * (1.0 / 9.0 + s2 * (1.0 / 11.0 + s2 * (1.0 / 13.0)))))));
    let ln_m = 2.0 * atanh;
    if halve {
        ln_m + std::f32::consts::LN_2
    } else {
        ln_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn match_libm_closely() {
        for i in -4000..=4000 {
            let x = i as f32 * 0.01;
            let rel = |a: f32, b: f32| (a - b).abs() / b.abs().max(1e-30);
            assert!(rel(exp(x), x.exp()) < 4e-7, "exp({x})");
            assert!(
                (exp_m1(x) - x.exp_m1()).abs() <= 4e-7 * x.exp_m1().abs().max(1e-3),
                "exp_m1({x})"
            );
            assert!(
                (tanh(x) - x.tanh()).abs() <= 3e-7 * x.tanh().abs().max(1e-2),
                "tanh({x})"
            );
            assert!(
                (sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs() < 3e-7,
                "sigmoid({x})"
            );
            let sp = (x as f64).exp().ln_1p() as f32;
            assert!(rel(softplus(x), sp) < 1e-6, "softplus({x})");
        }
        assert!(exp(-1000.0) >= 0.0 && exp(1000.0).is_finite());
        for i in 0..=10_000 {
            let u = i as f32 * 1e-4;
            let want = (u as f64).ln_1p();
            assert!(
                (ln_1p_unit(u) as f64 - want).abs() <= 2.5e-7 * want.max(1e-30),
                "ln_1p_unit({u})"
            );
        }
        assert_eq!(ln_1p_unit(0.0), 0.0);
    }
}
