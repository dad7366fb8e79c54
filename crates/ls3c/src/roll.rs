//! Circular shift of the last axis, the translation `S(Δθ)` of eq. (5) on a state vector:
//! `y_i = x_{(i + offset) mod D}`.
//!
//! Derivative: the adjoint shift, `∂L/∂x_{(i + offset) mod D} = ∂L/∂y_i`.

use nn::{Op, Tensor, Var};

/// `y_i = x_{(i + offset) mod D}` along the last axis.
pub struct Roll {
    /// The shift; negative values shift the other way.
    pub offset: isize,
}

fn src(i: usize, offset: isize, d: usize) -> usize {
    (i as isize + offset).rem_euclid(d as isize) as usize
}

impl Op for Roll {
    fn name(&self) -> &'static str {
        "roll"
    }

    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        let d = x[0].shape().last();
        let mut out = vec![0.0; x[0].numel()];
        for (o, xr) in out.chunks_exact_mut(d).zip(x[0].data().chunks_exact(d)) {
            for (i, v) in o.iter_mut().enumerate() {
                *v = xr[src(i, self.offset, d)];
            }
        }
        Tensor::from_vec(out, x[0].shape())
    }

    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let d = x[0].shape().last();
        let mut out = vec![0.0; x[0].numel()];
        for (o, gr) in out.chunks_exact_mut(d).zip(g.data().chunks_exact(d)) {
            for (i, &gi) in gr.iter().enumerate() {
                o[src(i, self.offset, d)] += gi;
            }
        }
        vec![Some(Tensor::from_vec(out, x[0].shape()))]
    }
}

/// `y_i = x_{(i + offset) mod D}` along the last axis of `x`.
pub fn roll(x: Var<'_>, offset: isize) -> Var<'_> {
    x.apply(Roll { offset }, &[])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nn::gradcheck::{assert_grads, rand_tensor};

    #[test]
    fn shifts_and_wraps() {
        let t = nn::tape();
        let x = t.constant(Tensor::from_vec(vec![1.0, 2.0, 3.0, 4.0], [1, 4]));
        assert_eq!(roll(x, 1).value().data(), &[2.0, 3.0, 4.0, 1.0]);
        assert_eq!(roll(x, -1).value().data(), &[4.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn gradient_is_the_adjoint_shift() {
        for off in [-2, 1, 5] {
            assert_grads(&[rand_tensor(&[3, 4], -1.0, 1.0, 1)], |v| roll(v[0], off));
        }
    }
}
