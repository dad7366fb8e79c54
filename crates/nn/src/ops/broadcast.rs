//! Numpy-style broadcasting for the binary elementwise ops, and its adjoint (summing a gradient
//! back to an input's shape).

use crate::kernels::par_loop;
use crate::{Shape, Tensor, MAX_RANK};

/// The broadcast shape of `a` and `b` (dimensions aligned on the right, size 1 stretches).
///
/// # Panics
/// If a pair of dimensions differs and neither is 1; the message names `op` and both shapes.
#[track_caller]
pub fn broadcast_shape(op: &str, a: Shape, b: Shape) -> Shape {
    if a == b {
        return a;
    }
    let r = a.rank().max(b.rank());
    let mut out = [1usize; MAX_RANK];
    for (i, o) in out.iter_mut().enumerate().take(r) {
        let da = dim_from_right(a, r - 1 - i);
        let db = dim_from_right(b, r - 1 - i);
        assert!(
            da == db || da == 1 || db == 1,
            "op `{op}`: shapes {a:?} and {b:?} do not broadcast"
        );
        *o = da.max(db);
    }
    Shape::new(&out[..r])
}

fn dim_from_right(s: Shape, k: usize) -> usize {
    if k < s.rank() {
        s.dims()[s.rank() - 1 - k]
    } else {
        1
    }
}

/// Strides (in elements) of `s` seen in the 4-D frame of `out`, 0 where `s` broadcasts.
fn strides_in(s: Shape, out: Shape) -> ([usize; 4], [usize; 4]) {
    let mut dims = [1usize; 4];
    let mut st = [0usize; 4];
    let off = 4 - out.rank();
    dims[off..].copy_from_slice(out.dims());
    let mut stride = 1;
    for k in 0..s.rank() {
        let d = s.dims()[s.rank() - 1 - k];
        st[3 - k] = if d == 1 { 0 } else { stride };
        stride *= d;
    }
    (dims, st)
}

/// `f(a, b)` with broadcasting, producing `out` shape.
pub fn zip_broadcast(
    a: &Tensor,
    b: &Tensor,
    out: Shape,
    f: impl Fn(f32, f32) -> f32 + Sync,
) -> Tensor {
    if a.shape() == b.shape() {
        return Tensor::from_vec(par_loop::zip(a.data(), b.data(), f), out);
    }
    let (ad, bd) = (a.data(), b.data());
    if b.numel() == 1 {
        let y = bd[0];
        return Tensor::from_vec(
            par_loop::map(
                ad,
                #[inline(always)]
                |x| f(x, y),
            ),
            out,
        );
    }
    if a.numel() == 1 {
        let x = ad[0];
        return Tensor::from_vec(
            par_loop::map(
                bd,
                #[inline(always)]
                |y| f(x, y),
            ),
            out,
        );
    }
    let (dims, sa) = strides_in(a.shape(), out);
    let (_, sb) = strides_in(b.shape(), out);
    let mut o = Vec::with_capacity(out.numel());
    for i0 in 0..dims[0] {
        for i1 in 0..dims[1] {
            for i2 in 0..dims[2] {
                let oa = i0 * sa[0] + i1 * sa[1] + i2 * sa[2];
                let ob = i0 * sb[0] + i1 * sb[1] + i2 * sb[2];
                match (sa[3], sb[3]) {
                    (1, 1) => o.extend(
                        ad[oa..oa + dims[3]]
                            .iter()
                            .zip(&bd[ob..ob + dims[3]])
                            .map(|(&x, &y)| f(x, y)),
                    ),
                    (1, 0) => o.extend(ad[oa..oa + dims[3]].iter().map(|&x| f(x, bd[ob]))),
                    (0, 1) => o.extend(bd[ob..ob + dims[3]].iter().map(|&y| f(ad[oa], y))),
                    _ => o.extend(std::iter::repeat_n(f(ad[oa], bd[ob]), dims[3])),
                }
            }
        }
    }
    Tensor::from_vec(o, out)
}

/// Sums `g` (of a broadcast shape) down to `shape`: the adjoint of broadcasting.
pub fn reduce_to(g: &Tensor, shape: Shape) -> Tensor {
    if g.shape() == shape {
        return g.clone();
    }
    if shape.numel() == g.numel() {
        return g.reshape(shape);
    }
    let gd = g.data();
    if shape.numel() == 1 {
        return Tensor::from_vec(vec![g.sum_all() as f32], shape);
    }
    let (dims, st) = strides_in(shape, g.shape());
    let mut o = vec![0.0f32; shape.numel()];
    let mut idx = 0;
    for i0 in 0..dims[0] {
        for i1 in 0..dims[1] {
            for i2 in 0..dims[2] {
                let base = i0 * st[0] + i1 * st[1] + i2 * st[2];
                let row = &gd[idx..idx + dims[3]];
                if st[3] == 1 {
                    for (d, &v) in o[base..base + dims[3]].iter_mut().zip(row) {
                        *d += v;
                    }
                } else {
                    o[base] += row.iter().sum::<f32>();
                }
                idx += dims[3];
            }
        }
    }
    Tensor::from_vec(o, shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_and_column_broadcast() {
        let a = Tensor::from_vec(vec![1., 2., 3., 4., 5., 6.], [2, 3]);
        let row = Tensor::from_vec(vec![10., 20., 30.], [3]);
        let col = Tensor::from_vec(vec![100., 200.], [2, 1]);
        let s = broadcast_shape("t", a.shape(), row.shape());
        assert_eq!(
            zip_broadcast(&a, &row, s, |x, y| x + y).data(),
            &[11., 22., 33., 14., 25., 36.]
        );
        assert_eq!(
            zip_broadcast(&a, &col, s, |x, y| x + y).data(),
            &[101., 102., 103., 204., 205., 206.]
        );
        assert_eq!(reduce_to(&a, row.shape()).data(), &[5., 7., 9.]);
        assert_eq!(reduce_to(&a, col.shape()).data(), &[6., 15.]);
    }
}
