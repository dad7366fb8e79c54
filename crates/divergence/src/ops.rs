//! Ops the distances need that `nn` lacks: `1 − eˣ` without cancellation, and a square root and a
//! norm with subgradient 0 at their kink, so that a distance is differentiable everywhere,
//! including at `p = q`.

use nn::ops::unary::UnaryFn;
use nn::{Op, Tensor, Var};

/// `y = √max(x, 0)`.
///
/// Derivative: `1 / (2y)` where `x > 0`, and 0 elsewhere (the subgradient chosen at the kink).
pub struct SafeSqrt;

impl UnaryFn for SafeSqrt {
    const NAME: &'static str = "safe_sqrt";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        x.max(0.0).sqrt()
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        if y > 0.0 {
            0.5 / y
        } else {
            0.0
        }
    }
}

/// `y = 1 − eˣ = −expm1(x)`, accurate near `x = 0` where `1 − exp(x)` cancels: turns a log
/// Bhattacharyya coefficient into a squared Hellinger distance.
///
/// Derivative: `dy/dx = −eˣ = y − 1`.
pub struct OneMinusExp;

impl UnaryFn for OneMinusExp {
    const NAME: &'static str = "one_minus_exp";
    #[inline(always)]
    fn f(&self, x: f32) -> f32 {
        -x.exp_m1()
    }
    #[inline(always)]
    fn df(&self, _x: f32, y: f32) -> f32 {
        y - 1.0
    }
}

/// `1 − eˣ` elementwise ([`OneMinusExp`]).
pub fn one_minus_exp(x: Var<'_>) -> Var<'_> {
    x.unary(OneMinusExp)
}

/// The Euclidean norm over the last axis, `y = √(Σ_i x_i²)`: `[.., d]` → `[..]`.
///
/// Derivative: `∂y/∂x_i = x_i / y`, and 0 where `y = 0`. Computed without overflow for tiny or
/// huge entries by scaling with the row maximum.
pub struct Norm2;

impl Op for Norm2 {
    fn name(&self) -> &'static str {
        "norm2"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let s = x[0].shape();
        let d = s.last();
        let out: Vec<f32> = x[0]
            .data()
            .chunks_exact(d)
            .map(|row| {
                let m = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                if m == 0.0 {
                    return 0.0;
                }
                let ss: f64 = row.iter().map(|v| ((v / m) as f64).powi(2)).sum();
                m * ss.sqrt() as f32
            })
            .collect();
        Tensor::from_vec(out, s.without(s.rank() - 1))
    }
    fn backward(&self, x: &[&Tensor], y: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let d = x[0].shape().last();
        let mut out = vec![0.0; x[0].numel()];
        for (r, (o, xr)) in out
            .chunks_exact_mut(d)
            .zip(x[0].data().chunks_exact(d))
            .enumerate()
        {
            let (yr, gr) = (y.data()[r], g.data()[r]);
            if yr > 0.0 {
                for (o, v) in o.iter_mut().zip(xr) {
                    *o = gr * v / yr;
                }
            }
        }
        vec![Some(Tensor::from_vec(out, x[0].shape()))]
    }
}

/// `√max(x, 0)` elementwise, with gradient 0 at 0 ([`SafeSqrt`]).
pub fn safe_sqrt(x: Var<'_>) -> Var<'_> {
    x.unary(SafeSqrt)
}

/// `‖x‖₂` over the last axis ([`Norm2`]).
///
/// # Panics
/// If `x` is a scalar.
pub fn norm2(x: Var<'_>) -> Var<'_> {
    assert!(x.shape().rank() >= 1, "op `norm2`: needs at least one axis");
    x.apply(Norm2, &[])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::gradcheck::{assert_grads, rand_away_from_zero, rand_tensor};
    use nn::tape;

    #[test]
    fn values_and_gradients() {
        let t = tape();
        let x = t.constant(Tensor::from_vec(
            vec![3.0, 4.0, 0.0, 0.0, 1e-30, 0.0],
            [3, 2],
        ));
        assert_eq!(norm2(x).value().data(), &[5.0, 0.0, 1e-30]);
        assert_grads(&[rand_away_from_zero(&[3, 4], 0.1, 1.0, 1)], |v| {
            norm2(v[0])
        });
        assert_grads(&[rand_tensor(&[5], 0.2, 2.0, 2)], |v| safe_sqrt(v[0]));
        assert_grads(&[rand_tensor(&[5], -3.0, 1.0, 3)], |v| one_minus_exp(v[0]));
        let tiny = t.constant(Tensor::from_vec(vec![-1e-9], [1]));
        assert!((one_minus_exp(tiny).item() - 1e-9).abs() < 1e-15);
    }

    #[test]
    fn gradient_at_zero_is_zero_not_nan() {
        let t = tape();
        let x = t.leaf(Tensor::zeros([2, 3]));
        let loss = norm2(x).sum() + safe_sqrt(x).sum();
        let g = t.backward(loss).unwrap();
        assert!(g.wrt(x).unwrap().data().iter().all(|v| *v == 0.0));
    }
}
