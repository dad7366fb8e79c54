//! The dense f32 tensor: contiguous, row-major, rank 0 to 4.
//!
//! The data sits behind an [`Arc`], so cloning a tensor or reshaping it is cheap and shares memory;
//! writing through [`Tensor::data_mut`] copies only when the data is shared.

use std::fmt;
use std::sync::Arc;

use rand::Rng;

/// Largest supported rank.
pub const MAX_RANK: usize = 4;

/// A tensor shape of rank 0 to [`MAX_RANK`]; rank 0 is a scalar.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shape {
    dims: [usize; MAX_RANK],
    rank: usize,
}

impl Shape {
    /// Builds a shape from its dimensions.
    ///
    /// # Panics
    /// If there are more than [`MAX_RANK`] dimensions.
    #[track_caller]
    pub fn new(dims: &[usize]) -> Self {
        assert!(
            dims.len() <= MAX_RANK,
            "shape {dims:?}: rank above {MAX_RANK}"
        );
        let mut d = [1; MAX_RANK];
        d[..dims.len()].copy_from_slice(dims);
        Shape {
            dims: d,
            rank: dims.len(),
        }
    }

    /// The scalar shape `[]`.
    pub const fn scalar() -> Self {
        Shape {
            dims: [1; MAX_RANK],
            rank: 0,
        }
    }

    /// The dimensions.
    pub fn dims(&self) -> &[usize] {
        &self.dims[..self.rank]
    }

    /// Number of dimensions.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Number of elements.
    pub fn numel(&self) -> usize {
        self.dims().iter().product()
    }

    /// Size of the last dimension (1 for a scalar).
    pub fn last(&self) -> usize {
        if self.rank == 0 {
            1
        } else {
            self.dims[self.rank - 1]
        }
    }

    /// Number of rows when the tensor is seen as a matrix `[numel / last, last]`.
    pub fn rows(&self) -> usize {
        self.numel() / self.last().max(1)
    }

    /// Size of dimension `axis`.
    ///
    /// # Panics
    /// If `axis >= rank`.
    #[track_caller]
    pub fn dim(&self, axis: usize) -> usize {
        assert!(
            axis < self.rank,
            "axis {axis} out of range for shape {:?}",
            self.dims()
        );
        self.dims[axis]
    }

    /// This shape with dimension `axis` replaced by `size`.
    pub fn with_dim(&self, axis: usize, size: usize) -> Self {
        let mut s = *self;
        s.dims[axis] = size;
        s
    }

    /// This shape with dimension `axis` removed.
    pub fn without(&self, axis: usize) -> Self {
        let mut v: Vec<usize> = self.dims().to_vec();
        v.remove(axis);
        Shape::new(&v)
    }
}

impl fmt::Debug for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.dims())
    }
}

impl From<&[usize]> for Shape {
    fn from(d: &[usize]) -> Self {
        Shape::new(d)
    }
}

impl<const N: usize> From<[usize; N]> for Shape {
    fn from(d: [usize; N]) -> Self {
        Shape::new(&d)
    }
}

impl From<&Vec<usize>> for Shape {
    fn from(d: &Vec<usize>) -> Self {
        Shape::new(d)
    }
}

/// A dense, contiguous, row-major f32 tensor.
#[derive(Clone)]
pub struct Tensor {
    shape: Shape,
    data: Arc<Vec<f32>>,
}

impl Tensor {
    /// Wraps `data` with `shape`.
    ///
    /// # Panics
    /// If `data.len()` differs from the number of elements of `shape`.
    #[track_caller]
    pub fn from_vec(data: Vec<f32>, shape: impl Into<Shape>) -> Self {
        let shape = shape.into();
        assert_eq!(
            data.len(),
            shape.numel(),
            "Tensor::from_vec: {} values for shape {shape:?}",
            data.len()
        );
        Tensor {
            shape,
            data: Arc::new(data),
        }
    }

    /// Copies `data` into a tensor of `shape`.
    ///
    /// # Panics
    /// If the lengths differ.
    #[track_caller]
    pub fn from_slice(data: &[f32], shape: impl Into<Shape>) -> Self {
        Self::from_vec(data.to_vec(), shape)
    }

    /// A tensor filled with `value`.
    pub fn full(shape: impl Into<Shape>, value: f32) -> Self {
        let shape = shape.into();
        Tensor {
            shape,
            data: Arc::new(vec![value; shape.numel()]),
        }
    }

    /// A tensor of zeros.
    pub fn zeros(shape: impl Into<Shape>) -> Self {
        Self::full(shape, 0.0)
    }

    /// A tensor of ones.
    pub fn ones(shape: impl Into<Shape>) -> Self {
        Self::full(shape, 1.0)
    }

    /// A rank-0 tensor.
    pub fn scalar(value: f32) -> Self {
        Tensor {
            shape: Shape::scalar(),
            data: Arc::new(vec![value]),
        }
    }

    /// Values drawn uniformly from `[lo, hi)`.
    pub fn uniform(shape: impl Into<Shape>, lo: f32, hi: f32, rng: &mut impl Rng) -> Self {
        let shape = shape.into();
        let data = (0..shape.numel())
            .map(|_| rng.random_range(lo..hi))
            .collect();
        Tensor {
            shape,
            data: Arc::new(data),
        }
    }

    /// Standard normal values (Box–Muller), scaled by `std`.
    pub fn randn(shape: impl Into<Shape>, std: f32, rng: &mut impl Rng) -> Self {
        let shape = shape.into();
        let data = (0..shape.numel())
            .map(|_| std * standard_normal(rng))
            .collect();
        Tensor {
            shape,
            data: Arc::new(data),
        }
    }

    /// A one-hot encoding: `indices` of shape `s` give a tensor of shape `s + [classes]`.
    ///
    /// # Panics
    /// If an index is `>= classes` or the result would exceed rank 4.
    #[track_caller]
    pub fn one_hot(indices: &[usize], batch_shape: impl Into<Shape>, classes: usize) -> Self {
        let bs = batch_shape.into();
        assert_eq!(
            bs.numel(),
            indices.len(),
            "one_hot: {} indices for shape {bs:?}",
            indices.len()
        );
        let mut dims = bs.dims().to_vec();
        dims.push(classes);
        let mut data = vec![0.0; indices.len() * classes];
        for (row, &i) in indices.iter().enumerate() {
            assert!(i < classes, "one_hot: index {i} >= {classes} classes");
            data[row * classes + i] = 1.0;
        }
        Tensor::from_vec(data, Shape::new(&dims))
    }

    /// The shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The dimensions.
    pub fn dims(&self) -> &[usize] {
        self.shape.dims()
    }

    /// Number of elements.
    pub fn numel(&self) -> usize {
        self.data.len()
    }

    /// The values in row-major order.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Mutable access to the values; copies them first if they are shared.
    pub fn data_mut(&mut self) -> &mut [f32] {
        Arc::make_mut(&mut self.data).as_mut_slice()
    }

    /// Takes the values out, copying only if they are shared.
    pub fn into_vec(self) -> Vec<f32> {
        Arc::try_unwrap(self.data).unwrap_or_else(|a| (*a).clone())
    }

    /// The single value of a one-element tensor.
    ///
    /// # Panics
    /// If the tensor has more than one element.
    #[track_caller]
    pub fn item(&self) -> f32 {
        assert_eq!(
            self.numel(),
            1,
            "item() on a tensor of shape {:?}",
            self.shape
        );
        self.data[0]
    }

    /// The same data with another shape (no copy).
    ///
    /// # Panics
    /// If the element counts differ.
    #[track_caller]
    pub fn reshape(&self, shape: impl Into<Shape>) -> Tensor {
        let shape = shape.into();
        assert_eq!(
            shape.numel(),
            self.numel(),
            "reshape: cannot view {:?} as {shape:?}",
            self.shape
        );
        Tensor {
            shape,
            data: self.data.clone(),
        }
    }

    /// Applies `f` to every element, giving a new tensor.
    pub fn map(&self, f: impl Fn(f32) -> f32) -> Tensor {
        Tensor {
            shape: self.shape,
            data: Arc::new(self.data.iter().map(|&x| f(x)).collect()),
        }
    }

    /// Combines two tensors of the same shape elementwise.
    ///
    /// # Panics
    /// If the shapes differ.
    #[track_caller]
    pub fn zip_map(&self, other: &Tensor, f: impl Fn(f32, f32) -> f32) -> Tensor {
        assert_eq!(
            self.shape, other.shape,
            "zip_map: shapes {:?} and {:?}",
            self.shape, other.shape
        );
        let data = self
            .data
            .iter()
            .zip(other.data.iter())
            .map(|(&a, &b)| f(a, b))
            .collect();
        Tensor {
            shape: self.shape,
            data: Arc::new(data),
        }
    }

    /// Adds `other * alpha` into `self` in place.
    ///
    /// # Panics
    /// If the element counts differ.
    #[track_caller]
    pub fn add_assign_scaled(&mut self, other: &Tensor, alpha: f32) {
        assert_eq!(
            self.numel(),
            other.numel(),
            "add_assign: shapes {:?} and {:?}",
            self.shape,
            other.shape
        );
        for (a, &b) in self.data_mut().iter_mut().zip(other.data.iter()) {
            *a += alpha * b;
        }
    }

    /// Sum of all elements, accumulated in f64.
    pub fn sum_all(&self) -> f64 {
        self.data.iter().map(|&x| x as f64).sum()
    }

    /// Largest absolute difference to `other`.
    ///
    /// # Panics
    /// If the shapes differ.
    #[track_caller]
    pub fn max_abs_diff(&self, other: &Tensor) -> f32 {
        assert_eq!(
            self.shape, other.shape,
            "max_abs_diff: shapes {:?} and {:?}",
            self.shape, other.shape
        );
        self.data
            .iter()
            .zip(other.data.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max)
    }

    /// Whether every element is finite.
    pub fn all_finite(&self) -> bool {
        self.data.iter().all(|x| x.is_finite())
    }
}

impl fmt::Debug for Tensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.numel().min(8);
        write!(f, "Tensor{:?} {:?}", self.shape, &self.data[..n])?;
        if self.numel() > n {
            write!(f, "...")?;
        }
        Ok(())
    }
}

/// One standard normal sample by the Box–Muller transform.
pub fn standard_normal(rng: &mut impl Rng) -> f32 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random::<f64>();
    ((-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reshape_shares_and_write_copies() {
        let a = Tensor::from_vec((0..6).map(|x| x as f32).collect(), [2, 3]);
        let mut b = a.reshape([3, 2]);
        assert_eq!(b.dims(), &[3, 2]);
        b.data_mut()[0] = 9.0;
        assert_eq!(a.data()[0], 0.0);
        assert_eq!(b.data()[0], 9.0);
    }

    #[test]
    fn one_hot_places_ones() {
        let t = Tensor::one_hot(&[2, 0], [2], 3);
        assert_eq!(t.dims(), &[2, 3]);
        assert_eq!(t.data(), &[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
    }
}
