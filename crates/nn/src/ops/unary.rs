//! The shared machinery of elementwise unary ops: each op file supplies `f` and its derivative.

use crate::kernels::par_loop;
use crate::{Op, Tensor, Var};

/// An elementwise function and its derivative.
pub trait UnaryFn: Send + Sync + 'static {
    /// Name used in error messages.
    const NAME: &'static str;
    /// The function.
    fn f(&self, x: f32) -> f32;
    /// `dy/dx` given the input `x` and the output `y = f(x)` (whichever is cheaper to use).
    fn df(&self, x: f32, y: f32) -> f32;
}

/// The [`Op`] of a [`UnaryFn`].
pub struct Unary<F>(pub F);

impl<F: UnaryFn> Op for Unary<F> {
    fn name(&self) -> &'static str {
        F::NAME
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        Tensor::from_vec(
            par_loop::map(
                x[0].data(),
                #[inline(always)]
                |v| self.0.f(v),
            ),
            x[0].shape(),
        )
    }
    fn backward(&self, x: &[&Tensor], y: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        let (xd, yd, gd) = (x[0].data(), y.data(), g.data());
        let mut out = vec![0.0; xd.len()];
        par_loop::fill_indexed(
            &mut out,
            #[inline(always)]
            |start, chunk| {
                let n = chunk.len();
                let (xs, ys, gs) = (&xd[start..][..n], &yd[start..][..n], &gd[start..][..n]);
                for (((o, &x), &y), &g) in chunk.iter_mut().zip(xs).zip(ys).zip(gs) {
                    *o = g * self.0.df(x, y);
                }
            },
        );
        vec![Some(Tensor::from_vec(out, x[0].shape()))]
    }
}

impl<'t> Var<'t> {
    /// Applies an elementwise function.
    pub fn unary(self, f: impl UnaryFn) -> Var<'t> {
        self.apply(Unary(f), &[])
    }
}
