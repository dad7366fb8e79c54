//! Scalar helpers shared by several ops. They are branch-free so that elementwise loops over them
//! vectorise; `exp` here is a polynomial accurate to about 2 ulp, replacing libm calls that do not.

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
// 1.5·2²³: adding and subtracting it rounds an f32 of magnitude < 2²² to the nearest integer.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// `eˣ`, clamped to the finite range (inputs beyond ±87 saturate to `e^±87`); relative error
/// below 3e-7.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let n = (x * LOG2E + ROUND_MAGIC) - ROUND_MAGIC;
    let r = x - n * LN2_HI - n * LN2_LO;
    // Taylor series of e^r to degree 7 on |r| ≤ ln2/2: truncation error below 1e-8.
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    f32::from_bits(((n as i32 + 127) << 23) as u32) * p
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
    x.max(0.0) + exp(-x.abs()).ln_1p()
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
    }
}
